// TF.js graph-model weights: model.json's weightsManifest + its binary shards, decoded like
// tfjs-core io.decodeWeights (io_utils.ts). Deviation: every value comes out as float32 (int32 and
// bool converted), since the consumers are float networks; and a duplicate name is an error where
// TF.js silently keeps the last one.
#include "skysweep/detect/tfjs_weights.h"

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <sstream>
#include <unordered_set>

#include "skysweep/core/error.h"
#include "skysweep/core/json_checked.h"
#include "skysweep/io/image_io.h"

namespace skysweep::detect {
namespace fs = std::filesystem;
namespace {

using Json = nlohmann::json;

Json ReadJsonFile(const std::string& path) {
  return ::skysweep::internal::ParseJson(ReadFileToString(path, "TF.js model file"), path);
}

// How one weight's elements are stored in the shard bytes.
enum class Storage { kFloat32, kInt32, kBool, kFloat16, kUint8Affine, kUint16Affine };

struct Encoding {
  Storage storage = Storage::kFloat32;
  std::size_t bytes_each = 4;
  double scale = 1, min = 0;  // affine quantisation only
  bool round_to_int = false;  // affine-quantised int32: Math.round(q * scale + min)
};

Encoding ParseEncoding(const Json& spec, const std::string& dtype, const std::string& where) {
  Encoding e;
  const auto q = spec.find("quantization");
  if (q == spec.end() || q->is_null()) {
    if (dtype == "float32") return {Storage::kFloat32, 4};
    if (dtype == "int32") return {Storage::kInt32, 4};
    if (dtype == "bool") return {Storage::kBool, 1};
    SKYSWEEP_FAIL() << where << ": unknown dtype '" << dtype
                    << "' (expected float32, int32 or bool)";
  }
  SKYSWEEP_REQUIRE(q->is_object()) << where << ": 'quantization' must be an object";
  const auto qd = q->find("dtype");
  SKYSWEEP_REQUIRE(qd != q->end() && qd->is_string())
      << where << ": quantization without a 'dtype'";
  const std::string qdtype = qd->get<std::string>();
  SKYSWEEP_REQUIRE(dtype == "float32" || dtype == "int32")
      << where << ": unknown dtype '" << dtype
      << "' for a quantised weight (expected float32 or int32)";
  if (qdtype == "float16") {
    // TF.js: float16 quantisation only of float32 weights; no scale / min.
    SKYSWEEP_REQUIRE(dtype == "float32") << where << ": float16 quantisation of a " << dtype
                                         << " weight (TF.js allows float32 only)";
    return {Storage::kFloat16, 2};
  }
  SKYSWEEP_REQUIRE(qdtype == "uint8" || qdtype == "uint16")
      << where << ": unknown quantization dtype '" << qdtype
      << "' (expected float16, uint8 or uint16)";
  const auto s = q->find("scale");
  const auto m = q->find("min");
  SKYSWEEP_REQUIRE(s != q->end() && s->is_number() && m != q->end() && m->is_number())
      << where << ": " << qdtype << " quantization needs numeric 'scale' and 'min'";
  e.storage = qdtype == "uint8" ? Storage::kUint8Affine : Storage::kUint16Affine;
  e.bytes_each = qdtype == "uint8" ? 1 : 2;
  e.scale = s->get<double>();
  e.min = m->get<double>();
  SKYSWEEP_REQUIRE(std::isfinite(e.scale) && std::isfinite(e.min))
      << where << ": " << qdtype << " quantization scale / min must be finite";
  e.round_to_int = dtype == "int32";
  return e;
}

// The manifest shape and its element count, bounded by `max_elements` (what the remaining bytes
// can hold) while multiplying, so neither the product nor the allocation can overflow.
std::vector<int64_t> ParseShape(const Json& spec, std::size_t max_elements, std::size_t bytes_left,
                                std::size_t bytes_each, const std::string& where,
                                std::size_t* count) {
  const auto it = spec.find("shape");
  SKYSWEEP_REQUIRE(it != spec.end() && it->is_array()) << where << ": 'shape' must be an array";
  std::vector<int64_t> shape;
  bool fits = true;
  std::size_t n = 1;
  for (const Json& d : *it) {
    SKYSWEEP_REQUIRE(d.is_number_integer() && d.get<int64_t>() >= 0)
        << where << ": shape " << it->dump() << " has a negative or non-integer dimension";
    const auto dim = static_cast<std::uint64_t>(d.get<int64_t>());
    shape.push_back(static_cast<int64_t>(dim));
    if (dim == 0) {
      n = 0;
    } else if (n != 0 && fits) {
      if (n > max_elements / dim)
        fits = false;
      else
        n *= static_cast<std::size_t>(dim);
    }
  }
  SKYSWEEP_REQUIRE(n == 0 || fits)
      << where << ": shape " << it->dump() << " needs more than the " << bytes_left
      << " bytes left in its shards (" << bytes_each << " per element; too short for the manifest)";
  *count = n;
  return shape;
}

// IEEE 754 binary16 -> binary32, exact for every input (subnormals, inf, nan with its payload).
float HalfToFloat(std::uint16_t h) {
  const std::uint32_t sign = static_cast<std::uint32_t>(h & 0x8000u) << 16;
  const std::uint32_t exp = (h >> 10) & 0x1Fu;
  const std::uint32_t mant = h & 0x3FFu;
  std::uint32_t bits;
  if (exp == 0) {
    // Zero or subnormal: mant * 2^-24, exactly representable as a normal float.
    const float v = std::ldexp(static_cast<float>(mant), -24);
    return sign ? -v : v;
  } else if (exp == 31) {
    bits = sign | 0x7F800000u | (mant << 13);
  } else {
    bits = sign | ((exp + 112u) << 23) | (mant << 13);
  }
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}

std::uint32_t LoadLe(const unsigned char* p, std::size_t bytes) {
  std::uint32_t v = 0;
  for (std::size_t k = 0; k < bytes; ++k) v |= static_cast<std::uint32_t>(p[k]) << (8 * k);
  return v;
}

void Decode(const Encoding& e, const unsigned char* src, std::size_t n, float* dst) {
  for (std::size_t i = 0; i < n; ++i) {
    const unsigned char* p = src + i * e.bytes_each;
    switch (e.storage) {
      case Storage::kFloat32: {
        const std::uint32_t u = LoadLe(p, 4);
        std::memcpy(&dst[i], &u, 4);
        break;
      }
      case Storage::kInt32:
        dst[i] = static_cast<float>(static_cast<std::int32_t>(LoadLe(p, 4)));
        break;
      case Storage::kBool:
        dst[i] = p[0] != 0 ? 1.0f : 0.0f;
        break;
      case Storage::kFloat16:
        dst[i] = HalfToFloat(static_cast<std::uint16_t>(LoadLe(p, 2)));
        break;
      case Storage::kUint8Affine:
      case Storage::kUint16Affine: {
        // TF.js computes q * scale + min in double and stores it in a Float32Array / Int32Array.
        const double v = static_cast<double>(LoadLe(p, e.bytes_each)) * e.scale + e.min;
        dst[i] = static_cast<float>(e.round_to_int ? std::floor(v + 0.5) : v);
        break;
      }
    }
  }
}

// The concatenation of one group's shards, in "paths" order.
std::vector<unsigned char> ReadGroupShards(const Json& group, const fs::path& folder,
                                           const std::string& where, std::string* shard_list) {
  const auto paths = group.find("paths");
  SKYSWEEP_REQUIRE(paths != group.end() && paths->is_array())
      << where << ": 'paths' must be an array of shard file names";
  std::vector<fs::path> files;
  std::uintmax_t total = 0;
  std::ostringstream list;
  for (const Json& p : *paths) {
    SKYSWEEP_REQUIRE(p.is_string()) << where << ": 'paths' must be an array of shard file names";
    const fs::path file = folder / p.get<std::string>();
    std::error_code ec;
    SKYSWEEP_REQUIRE(fs::is_regular_file(file, ec))
        << where << ": shard file " << file.string() << " not found";
    const std::uintmax_t size = fs::file_size(file, ec);
    SKYSWEEP_REQUIRE(!ec) << file.string() << ": cannot read the file size";
    total += size;
    list << (files.empty() ? "" : ", ") << p.get<std::string>();
    files.push_back(file);
  }
  SKYSWEEP_REQUIRE(total <= std::numeric_limits<std::size_t>::max() / 2)
      << where << ": shards too large (" << total << " bytes)";
  *shard_list = (files.empty() ? std::string("no shards") : list.str()) + ": " +
                std::to_string(total) + " bytes";
  std::vector<unsigned char> bytes(static_cast<std::size_t>(total));
  std::size_t at = 0;
  for (const fs::path& file : files) {
    std::ifstream in(file, std::ios::binary);
    SKYSWEEP_REQUIRE(in.good()) << file.string() << ": cannot open shard";
    std::error_code ec;
    const auto size = static_cast<std::size_t>(fs::file_size(file, ec));
    in.read(reinterpret_cast<char*>(bytes.data() + at), static_cast<std::streamsize>(size));
    SKYSWEEP_REQUIRE(static_cast<std::size_t>(in.gcount()) == size)
        << file.string() << ": read error in the shard (" << in.gcount() << " of " << size
        << " bytes)";
    at += size;
  }
  return bytes;
}

}  // namespace

const TfjsTensor* TfjsWeights::Find(std::string_view name) const {
  for (const TfjsTensor& t : tensors) {
    if (t.name == name) return &t;
  }
  return nullptr;
}

const TfjsTensor& TfjsWeights::Get(std::string_view name) const {
  const TfjsTensor* t = Find(name);
  SKYSWEEP_REQUIRE(t != nullptr) << model_path << ": no weight '" << name << "'";
  return *t;
}

TfjsWeights ReadTfjsWeights(const std::string& model_json_path) {
  const std::string& mp = model_json_path;
  const Json model = ReadJsonFile(mp);
  SKYSWEEP_REQUIRE(model.is_object()) << mp << ": not a TF.js model (the JSON is not an object)";
  const auto manifest = model.find("weightsManifest");
  SKYSWEEP_REQUIRE(manifest != model.end()) << mp << ": no weightsManifest (not a TF.js model?)";
  SKYSWEEP_REQUIRE(manifest->is_array()) << mp << ": weightsManifest must be an array of groups";

  TfjsWeights out;
  out.model_path = mp;
  std::unordered_set<std::string> names;
  const fs::path folder = fs::path(mp).parent_path();
  for (std::size_t g = 0; g < manifest->size(); ++g) {
    const Json& group = (*manifest)[g];
    const std::string gwhere = mp + ": weightsManifest[" + std::to_string(g) + "]";
    SKYSWEEP_REQUIRE(group.is_object()) << gwhere << ": a group must be an object";
    std::string shard_list;
    const std::vector<unsigned char> bytes = ReadGroupShards(group, folder, gwhere, &shard_list);
    const auto weights = group.find("weights");
    SKYSWEEP_REQUIRE(weights != group.end() && weights->is_array())
        << gwhere << ": 'weights' must be an array";

    std::size_t offset = 0;
    std::string last_name;
    for (std::size_t i = 0; i < weights->size(); ++i) {
      const Json& spec = (*weights)[i];
      const std::string iwhere = gwhere + ".weights[" + std::to_string(i) + "]";
      SKYSWEEP_REQUIRE(spec.is_object()) << iwhere << ": a weight must be an object";
      const auto name_it = spec.find("name");
      SKYSWEEP_REQUIRE(name_it != spec.end() && name_it->is_string()) << iwhere << ": no 'name'";
      TfjsTensor t;
      t.name = name_it->get<std::string>();
      const std::string where = mp + ": weight '" + t.name + "'";
      SKYSWEEP_REQUIRE(names.insert(t.name).second) << where << ": duplicate name in the manifest";
      const auto dtype_it = spec.find("dtype");
      SKYSWEEP_REQUIRE(dtype_it != spec.end() && dtype_it->is_string()) << where << ": no 'dtype'";
      t.dtype = dtype_it->get<std::string>();
      const Encoding enc = ParseEncoding(spec, t.dtype, where);

      const std::size_t left = bytes.size() - offset;
      std::size_t count = 0;
      t.shape = ParseShape(
          spec, left / enc.bytes_each, left, enc.bytes_each,
          where + " (byte offset " + std::to_string(offset) + " of " + shard_list + ")", &count);
      t.values.resize(count);
      Decode(enc, bytes.data() + offset, count, t.values.data());
      offset += count * enc.bytes_each;
      last_name = t.name;
      out.tensors.push_back(std::move(t));
    }
    SKYSWEEP_REQUIRE(offset == bytes.size())
        << gwhere << ": " << bytes.size() - offset << " leftover bytes in the shards ("
        << shard_list << ") after the last weight"
        << (last_name.empty() ? "" : " '" + last_name + "'") << " (the manifest describes "
        << offset << " bytes)";
  }
  return out;
}

}  // namespace skysweep::detect
