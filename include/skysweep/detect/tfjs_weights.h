// Reader of the weights of a TensorFlow.js graph model: the "weightsManifest" of model.json and the
// binary shards it names, decoded as tfjs-core's io.decodeWeights does (TF.js 4.x). Torch-free;
// the LibTorch backbone importer maps these tensors by name onto its parameters.
//
// File format (TF.js): weightsManifest = [{"paths": [shard, ...], "weights": [spec, ...]}, ...],
// spec = {"name", "shape", "dtype", "quantization"?}. A group's shards (paths relative to the
// folder of model.json) are concatenated in "paths" order and its weights lie back to back in that
// concatenation, little-endian, row-major in the manifest's shape, each taking
// (element count) x (stored bytes per element): float32 / int32 4, bool 1; quantised
// {"dtype": "float16"} 2 (IEEE half), {"dtype": "uint8"|"uint16", "scale": s, "min": m} 1 / 2
// (affine, v = q * s + m). Shapes keep TensorFlow's layouts: conv kernels HWIO, depthwise HWC1.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

namespace skysweep::detect {

struct TfjsTensor {
  std::string name;
  // As in the manifest (TF layout: conv HWIO, depthwise HWC1); empty = scalar.
  std::vector<int64_t> shape;
  // Row-major in `shape`, dequantised to float32. float16 -> float is exact (subnormals, inf and
  // nan included); affine q * s + m is computed in double and rounded to float32, as TF.js does;
  // int32 (also affine-quantised int32, rounded like Math.round) is converted to float, exactly
  // where |v| < 2^24; bool is 0 / 1.
  std::vector<float> values;
  // The manifest's dtype (what the graph sees): "float32" | "int32" | "bool".
  std::string dtype;
};

struct TfjsWeights {
  std::string model_path;           // the model.json read
  std::vector<TfjsTensor> tensors;  // manifest order (groups in order, weights in order)

  // The tensor called `name`, nullptr if there is none (names are unique: the reader checks).
  const TfjsTensor* Find(std::string_view name) const;
  // As Find; throws InputError "<model.json>: no weight '<name>'" if absent.
  const TfjsTensor& Get(std::string_view name) const;
};

// Reads model.json's weightsManifest and every shard it names. Throws InputError, one line naming
// the file and the weight, for: a missing or unreadable model.json or shard, invalid JSON, a
// missing or malformed weightsManifest, an unknown dtype or quantisation, a negative or non-integer
// dimension, a weight that runs past its group's bytes, leftover bytes after a group's last
// weight, and a duplicate name. Element counts are bounded by the bytes present before anything
// is allocated.
TfjsWeights ReadTfjsWeights(const std::string& model_json_path);

}  // namespace skysweep::detect
