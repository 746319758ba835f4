// The state an object carries from one key-frame to the next, as bytes: what `skysweep run
// --resume` stores after each key-frame so that a resumed run continues bit for bit (numbers are
// copied, never printed). Native byte order: a state file is read back on the machine that wrote
// it (the run's output folder), not exchanged.
//
//   StateWriter w;  w.Put(count); w.PutVector(points);   std::string bytes = w.Take();
//   StateReader r(bytes, "OUT/.skysweep/state.bin");  r.Get(&count); r.GetVector(&points);
//
// A reader that runs out of bytes, or meets a count larger than the bytes left, throws an
// InputError naming the source.
#pragma once

#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "skysweep/core/error.h"

namespace skysweep {

class StateWriter {
 public:
  template <typename T>
  void Put(const T& value) {
    static_assert(std::is_trivially_copyable_v<T>);
    bytes_.append(reinterpret_cast<const char*>(&value), sizeof(T));
  }
  template <typename T>
  void PutVector(const std::vector<T>& values) {
    static_assert(std::is_trivially_copyable_v<T>);
    Put<std::uint64_t>(values.size());
    bytes_.append(reinterpret_cast<const char*>(values.data()), values.size() * sizeof(T));
  }
  void PutString(std::string_view s) {
    Put<std::uint64_t>(s.size());
    bytes_.append(s.data(), s.size());
  }
  void PutStrings(const std::vector<std::string>& strings) {
    Put<std::uint64_t>(strings.size());
    for (const std::string& s : strings) PutString(s);
  }
  std::string Take() { return std::move(bytes_); }

 private:
  std::string bytes_;
};

class StateReader {
 public:
  // `source` names the bytes' origin in error messages.
  StateReader(std::string_view bytes, std::string source)
      : bytes_(bytes), source_(std::move(source)) {}

  template <typename T>
  void Get(T* value) {
    static_assert(std::is_trivially_copyable_v<T>);
    Need(sizeof(T));
    std::memcpy(value, bytes_.data() + pos_, sizeof(T));
    pos_ += sizeof(T);
  }
  template <typename T>
  void GetVector(std::vector<T>* values) {
    static_assert(std::is_trivially_copyable_v<T>);
    const std::uint64_t n = Count(sizeof(T));
    values->resize(n);
    if (n > 0) std::memcpy(values->data(), bytes_.data() + pos_, n * sizeof(T));
    pos_ += n * sizeof(T);
  }
  void GetString(std::string* s) {
    const std::uint64_t n = Count(1);
    s->assign(bytes_.data() + pos_, n);
    pos_ += n;
  }
  // A list written by PutStrings (each string at least its 8-byte length: the count is checked).
  std::vector<std::string> GetStrings() {
    const std::uint64_t n = Count(sizeof(std::uint64_t));
    std::vector<std::string> strings(n);
    for (std::string& s : strings) GetString(&s);
    return strings;
  }
  bool AtEnd() const { return pos_ == bytes_.size(); }
  const std::string& source() const { return source_; }

 private:
  void Need(std::size_t n) const {
    SKYSWEEP_REQUIRE(n <= bytes_.size() - pos_)
        << source_ << ": state ends at byte " << bytes_.size() << " (truncated)";
  }
  // A count followed by that many elements of `size` bytes, checked against the bytes left.
  std::uint64_t Count(std::size_t size) {
    std::uint64_t n = 0;
    Get(&n);
    SKYSWEEP_REQUIRE(n <= (bytes_.size() - pos_) / size)
        << source_ << ": byte offset " << pos_ << ": count " << n << " exceeds the state's size";
    return n;
  }

  std::string_view bytes_;
  std::string source_;
  std::size_t pos_ = 0;
};

}  // namespace skysweep
