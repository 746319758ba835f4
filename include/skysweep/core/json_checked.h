// Range-checked numbers from nlohmann::json. nlohmann's get<int>() / get<float>() convert a JSON
// float with a plain static_cast, which is undefined behaviour when the value does not fit
// ("width": 1e300). These helpers check the range in double first and throw InputError naming
// the field; every other type converts as get<T>() does (type errors stay nlohmann's).
#pragma once

#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <tuple>
#include <type_traits>
#include <vector>

#include "skysweep/core/error.h"

namespace skysweep::internal {

template <typename T>
struct IsStdVector : std::false_type {};
template <typename E, typename A>
struct IsStdVector<std::vector<E, A>> : std::true_type {};
template <typename T>
struct IsStdArray : std::false_type {};
template <typename E, std::size_t N>
struct IsStdArray<std::array<E, N>> : std::true_type {};

template <typename T>
T JsonGet(const nlohmann::json& v, std::string_view field) {
  if constexpr (IsStdVector<T>::value) {
    if (v.is_array()) {
      T out;
      out.reserve(v.size());
      for (const auto& e : v) out.push_back(JsonGet<typename T::value_type>(e, field));
      return out;
    }
  } else if constexpr (IsStdArray<T>::value) {
    if (v.is_array() && v.size() == std::tuple_size_v<T>) {
      T out{};
      for (std::size_t i = 0; i < out.size(); ++i)
        out[i] = JsonGet<typename T::value_type>(v[i], field);
      return out;
    }
  } else if constexpr (std::is_integral_v<T> && !std::is_same_v<T, bool>) {
    if (v.is_number_float()) {
      const double d = v.get<double>();
      // 2^63 and above do not fit int64; the bounds of smaller types are exact in double.
      const double hi =
          std::is_same_v<T, std::int64_t> || std::is_same_v<T, long long> || std::is_same_v<T, long>
              ? 9223372036854774784.0
              : static_cast<double>(std::numeric_limits<T>::max());
      SKYSWEEP_REQUIRE(std::isfinite(d) && d == std::floor(d) &&
                       d >= static_cast<double>(std::numeric_limits<T>::min()) && d <= hi)
          << field << ": " << d << " is not an integer in " << +std::numeric_limits<T>::min()
          << ".." << +std::numeric_limits<T>::max();
      return static_cast<T>(d);
    }
    if (v.is_number_unsigned()) {
      const auto u = v.get<std::uint64_t>();
      SKYSWEEP_REQUIRE(u <= static_cast<std::uint64_t>(std::numeric_limits<T>::max()))
          << field << ": " << u << " is above " << +std::numeric_limits<T>::max();
      return static_cast<T>(u);
    }
    if (v.is_number_integer()) {
      const auto n = v.get<std::int64_t>();
      SKYSWEEP_REQUIRE(n >= 0 || std::is_signed_v<T>)
          << field << ": " << n << " must not be negative";
      if constexpr (std::is_signed_v<T>) {
        SKYSWEEP_REQUIRE(n >= std::numeric_limits<T>::min() && n <= std::numeric_limits<T>::max())
            << field << ": " << n << " is outside " << +std::numeric_limits<T>::min() << ".."
            << +std::numeric_limits<T>::max();
      } else {
        SKYSWEEP_REQUIRE(static_cast<std::uint64_t>(n) <= std::numeric_limits<T>::max())
            << field << ": " << n << " is above " << +std::numeric_limits<T>::max();
      }
      return static_cast<T>(n);
    }
  } else if constexpr (std::is_same_v<T, float>) {
    if (v.is_number()) {
      const double d = v.get<double>();
      SKYSWEEP_REQUIRE(std::isfinite(d) && std::abs(d) <= std::numeric_limits<float>::max())
          << field << ": " << d << " is not a finite float";
      return static_cast<float>(d);
    }
  }
  return v.get<T>();
}

// j.value(key, fallback) with the checks of JsonGet.
template <typename T>
T JsonValue(const nlohmann::json& j, const char* key, const T& fallback) {
  if (!j.is_object()) return j.value(key, fallback);  // nlohmann's type error
  const auto it = j.find(key);
  if (it == j.end()) return fallback;
  return JsonGet<T>(*it, key);
}

// nlohmann::json::parse(text), its errors (bad syntax, or out_of_range for a number such as 1e999)
// as an InputError "<source>: invalid JSON: <what>".
inline nlohmann::json ParseJson(const std::string& text, std::string_view source) {
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    SKYSWEEP_FAIL() << source << ": invalid JSON: " << e.what();
  }
}

// One entry of a table of JSON key readers: the member kMember of the struct read as JsonGet of
// its own type; `field` names it in range errors. Further arguments of the table's reader type
// (a source file name, say) are accepted and unused, so one template serves every table:
//   constexpr std::pair<std::string_view, void (*)(Opts&, const json&, const std::string&)>
//       kReaders[] = {{"threads", ReadMember<&Opts::threads>}};
template <auto kMember, typename Struct, typename... Unused>
void ReadMember(Struct& s, const nlohmann::json& v, const std::string& field, const Unused&...) {
  s.*kMember = JsonGet<std::remove_reference_t<decltype(s.*kMember)>>(v, field);
}

// Throws InputError naming the first key of the object `j` that `known` lacks; `known` is the
// to_json of a default-constructed options struct, so the writer and the reader cannot disagree
// on the key set. A typo in an options file is an error, not a silently kept default.
inline void RejectUnknownKeys(const nlohmann::json& j, const nlohmann::json& known,
                              const char* what) {
  if (!j.is_object()) return;  // the readers report the type error
  for (const auto& item : j.items()) {
    if (!known.contains(item.key())) {
      SKYSWEEP_FAIL() << "unknown " << what << " '" << item.key() << "'";
    }
  }
}

}  // namespace skysweep::internal
