// Tests of the TF.js weights reader on small synthetic model.json + shard files: each storage
// (float32, int32, bool, float16, uint8 / uint16 affine), shards and groups, and every error class.
#include "skysweep/detect/tfjs_weights.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>
#include <vector>

#include "skysweep/core/error.h"

namespace skysweep::detect {
namespace {
namespace fs = std::filesystem;

class TfjsWeightsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    dir_ = fs::temp_directory_path() /
           ("skysweep_tfjs_" + std::to_string(::getpid()) + "_" + info->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Writes model.json with the given weightsManifest JSON text; returns its path.
  std::string WriteModel(const std::string& manifest) {
    const std::string path = (dir_ / "model.json").string();
    std::ofstream(path) << R"({"format": "graph-model", "modelTopology": {}, "weightsManifest": )"
                        << manifest << "}";
    return path;
  }
  void WriteBytes(const std::string& name, const std::vector<unsigned char>& bytes) {
    std::ofstream out(dir_ / name, std::ios::binary);
    out.write(reinterpret_cast<const char*>(bytes.data()),
              static_cast<std::streamsize>(bytes.size()));
  }
  // The InputError message of reading `path`; fails the test if none is thrown.
  std::string ErrorOf(const std::string& path) {
    try {
      ReadTfjsWeights(path);
    } catch (const InputError& e) {
      const std::string what = e.what();
      EXPECT_EQ(what.find('\n'), std::string::npos) << "not one line: " << what;
      return what;
    }
    ADD_FAILURE() << "no InputError for " << path;
    return "";
  }

  fs::path dir_;
};

void PutLe(std::vector<unsigned char>* out, std::uint32_t v, int bytes) {
  for (int k = 0; k < bytes; ++k) out->push_back(static_cast<unsigned char>(v >> (8 * k)));
}
void PutF32(std::vector<unsigned char>* out, float f) {
  std::uint32_t u;
  std::memcpy(&u, &f, 4);
  PutLe(out, u, 4);
}

TEST_F(TfjsWeightsTest, Float32Int32BoolInManifestOrder) {
  std::vector<unsigned char> b;
  const std::vector<float> w = {1.5f, -2.25f, 3e-39f /* subnormal float */, 0.0f, 1e30f, -7.0f};
  for (float f : w) PutF32(&b, f);
  PutLe(&b, static_cast<std::uint32_t>(-7), 4);
  PutLe(&b, 16777215u, 4);  // 2^24 - 1: exact in float
  b.push_back(0);
  b.push_back(1);
  b.push_back(2);  // TF.js bool bytes: any non-zero is true
  WriteBytes("w.bin", b);
  const std::string path = WriteModel(R"([{"paths": ["w.bin"], "weights": [
      {"name": "conv/w", "shape": [1, 2, 3], "dtype": "float32"},
      {"name": "shape/c", "shape": [2], "dtype": "int32"},
      {"name": "flag", "shape": [3], "dtype": "bool"}]}])");
  const TfjsWeights weights = ReadTfjsWeights(path);
  EXPECT_EQ(weights.model_path, path);
  ASSERT_EQ(weights.tensors.size(), 3u);
  EXPECT_EQ(weights.tensors[0].name, "conv/w");
  EXPECT_EQ(weights.tensors[0].shape, (std::vector<int64_t>{1, 2, 3}));
  EXPECT_EQ(weights.tensors[0].dtype, "float32");
  EXPECT_EQ(weights.tensors[0].values, w);  // bit-exact
  const TfjsTensor& c = weights.Get("shape/c");
  EXPECT_EQ(c.dtype, "int32");
  EXPECT_EQ(c.values, (std::vector<float>{-7.0f, 16777215.0f}));
  EXPECT_EQ(weights.Get("flag").values, (std::vector<float>{0.0f, 1.0f, 1.0f}));
  EXPECT_EQ(weights.Find("conv/w"), &weights.tensors[0]);
  EXPECT_EQ(weights.Find("conv"), nullptr);
  try {
    weights.Get("nope");
    ADD_FAILURE() << "Get of an absent weight did not throw";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()), path + ": no weight 'nope'");
  }
}

TEST_F(TfjsWeightsTest, Float16IncludingSubnormalsInfNan) {
  const std::vector<std::uint16_t> halves = {0x3155, 0x3C00, 0xC000, 0x0001, 0x03FF, 0x8000,
                                             0x7BFF, 0x0400, 0x7C00, 0xFC00, 0x7E00};
  std::vector<unsigned char> b;
  for (std::uint16_t h : halves) PutLe(&b, h, 2);
  PutLe(&b, 0x3555, 2);  // a scalar whose quantization object has no original_dtype
  WriteBytes("h.bin", b);
  const std::string path = WriteModel(R"([{"paths": ["h.bin"], "weights": [
      {"name": "h", "shape": [11], "dtype": "float32",
       "quantization": {"dtype": "float16", "original_dtype": "float32"}},
      {"name": "s", "shape": [], "dtype": "float32", "quantization": {"dtype": "float16"}}]}])");
  const TfjsWeights weights = ReadTfjsWeights(path);
  const std::vector<float>& v = weights.Get("h").values;
  ASSERT_EQ(v.size(), 11u);
  EXPECT_EQ(v[0], 0.16662598f);        // the graph's hard-swish 1/6, as stored
  EXPECT_EQ(v[0], 1365.0f / 8192.0f);  // 0x3155 = 2^-3 * (1 + 341/1024), exactly
  EXPECT_EQ(v[1], 1.0f);
  EXPECT_EQ(v[2], -2.0f);
  EXPECT_EQ(v[3], std::ldexp(1.0f, -24));     // smallest subnormal half
  EXPECT_EQ(v[4], std::ldexp(1023.0f, -24));  // largest subnormal half
  EXPECT_EQ(v[5], 0.0f);
  EXPECT_TRUE(std::signbit(v[5]));         // -0
  EXPECT_EQ(v[6], 65504.0f);               // largest half
  EXPECT_EQ(v[7], std::ldexp(1.0f, -14));  // smallest normal half
  EXPECT_EQ(v[8], std::numeric_limits<float>::infinity());
  EXPECT_EQ(v[9], -std::numeric_limits<float>::infinity());
  EXPECT_TRUE(std::isnan(v[10]));
  const TfjsTensor& s = weights.Get("s");
  EXPECT_TRUE(s.shape.empty());
  ASSERT_EQ(s.values.size(), 1u);  // a scalar has one element
  EXPECT_EQ(s.values[0], 0.33325195f);
}

TEST_F(TfjsWeightsTest, AffineUint8Uint16AndInt32) {
  std::vector<unsigned char> b = {0, 1, 255};  // uint8 -> q * 0.5 - 1
  PutLe(&b, 0, 2);
  PutLe(&b, 65535, 2);  // uint16 -> q * 0.001 + 2
  b.push_back(3);
  b.push_back(4);  // int32 from uint8: round(q * 0.5 + 0.25)
  WriteBytes("q.bin", b);
  const std::string path = WriteModel(R"([{"paths": ["q.bin"], "weights": [
      {"name": "u8", "shape": [3], "dtype": "float32",
       "quantization": {"dtype": "uint8", "scale": 0.5, "min": -1.0}},
      {"name": "u16", "shape": [2], "dtype": "float32",
       "quantization": {"dtype": "uint16", "scale": 0.001, "min": 2}},
      {"name": "i", "shape": [2], "dtype": "int32",
       "quantization": {"dtype": "uint8", "scale": 0.5, "min": 0.25}}]}])");
  const TfjsWeights weights = ReadTfjsWeights(path);
  EXPECT_EQ(weights.Get("u8").values, (std::vector<float>{-1.0f, -0.5f, 126.5f}));
  // TF.js: q * scale + min in double, then rounded to float32.
  EXPECT_EQ(weights.Get("u16").values,
            (std::vector<float>{2.0f, static_cast<float>(65535 * 0.001 + 2)}));
  EXPECT_EQ(weights.Get("i").values, (std::vector<float>{2.0f, 2.0f}));  // round(1.75), round(2.25)
}

TEST_F(TfjsWeightsTest, ShardsConcatenatedAndGroupsInOrder) {
  // Group 0: weight "a" (3 floats) spans shard a1 (8 bytes) and a2 (4 bytes); group 1: "b".
  std::vector<unsigned char> all;
  for (float f : {1.0f, 2.0f, 3.0f}) PutF32(&all, f);
  WriteBytes("a1.bin", std::vector<unsigned char>(all.begin(), all.begin() + 8));
  WriteBytes("a2.bin", std::vector<unsigned char>(all.begin() + 8, all.end()));
  fs::create_directories(dir_ / "sub");
  WriteBytes("sub/b.bin", {0x00, 0x3C, 0x00, 0x40});  // halves 1, 2
  const std::string path = WriteModel(R"([
      {"paths": ["a1.bin", "a2.bin"], "weights": [{"name": "a", "shape": [3], "dtype": "float32"}]},
      {"paths": ["sub/b.bin"], "weights": [
        {"name": "b", "shape": [2, 1], "dtype": "float32", "quantization": {"dtype": "float16"}},
        {"name": "empty", "shape": [0, 4], "dtype": "float32"}]}])");
  const TfjsWeights weights = ReadTfjsWeights(path);
  ASSERT_EQ(weights.tensors.size(), 3u);
  EXPECT_EQ(weights.tensors[0].values, (std::vector<float>{1.0f, 2.0f, 3.0f}));
  EXPECT_EQ(weights.tensors[1].values, (std::vector<float>{1.0f, 2.0f}));
  EXPECT_EQ(weights.tensors[2].shape, (std::vector<int64_t>{0, 4}));
  EXPECT_TRUE(weights.tensors[2].values.empty());
}

TEST_F(TfjsWeightsTest, MissingModelInvalidJsonNoManifest) {
  const std::string missing = (dir_ / "absent.json").string();
  EXPECT_EQ(ErrorOf(missing), missing + ": TF.js model file not found");
  const std::string bad = (dir_ / "bad.json").string();
  std::ofstream(bad) << "{\"weightsManifest\": [";
  EXPECT_EQ(ErrorOf(bad).rfind(bad + ": invalid JSON: ", 0), 0u);
  const std::string none = (dir_ / "none.json").string();
  std::ofstream(none) << R"({"modelTopology": {}})";
  EXPECT_EQ(ErrorOf(none), none + ": no weightsManifest (not a TF.js model?)");
}

TEST_F(TfjsWeightsTest, MissingShard) {
  const std::string path = WriteModel(R"([{"paths": ["gone.bin"], "weights": []}])");
  EXPECT_EQ(ErrorOf(path), path + ": weightsManifest[0]: shard file " +
                               (dir_ / "gone.bin").string() + " not found");
}

TEST_F(TfjsWeightsTest, TooShortAndLeftoverBytes) {
  WriteBytes("w.bin", std::vector<unsigned char>(10, 0));
  const std::string short_path = WriteModel(R"([{"paths": ["w.bin"], "weights": [
      {"name": "x", "shape": [2], "dtype": "float32"}, {"name": "y", "shape": [1], "dtype": "float32"}]}])");
  EXPECT_EQ(ErrorOf(short_path),
            short_path +
                ": weight 'y' (byte offset 8 of w.bin: 10 bytes): shape [1] needs more than "
                "the 2 bytes left in its shards (4 per element; too short for the manifest)");
  const std::string long_path = WriteModel(R"([{"paths": ["w.bin"], "weights": [
      {"name": "x", "shape": [2], "dtype": "float32"}]}])");
  EXPECT_EQ(ErrorOf(long_path), long_path +
                                    ": weightsManifest[0]: 2 leftover bytes in the shards "
                                    "(w.bin: 10 bytes) after the last weight 'x' (the "
                                    "manifest describes 8 bytes)");
}

TEST_F(TfjsWeightsTest, UnknownDtypeAndQuantization) {
  WriteBytes("w.bin", std::vector<unsigned char>(8, 0));
  std::string path = WriteModel(R"([{"paths": ["w.bin"], "weights": [
      {"name": "z", "shape": [1], "dtype": "complex64"}]}])");
  EXPECT_EQ(ErrorOf(path),
            path + ": weight 'z': unknown dtype 'complex64' (expected float32, int32 or bool)");
  path = WriteModel(R"([{"paths": ["w.bin"], "weights": [
      {"name": "z", "shape": [8], "dtype": "float32", "quantization": {"dtype": "int8", "scale": 1, "min": 0}}]}])");
  EXPECT_EQ(ErrorOf(path), path +
                               ": weight 'z': unknown quantization dtype 'int8' (expected float16, "
                               "uint8 or uint16)");
  path = WriteModel(R"([{"paths": ["w.bin"], "weights": [
      {"name": "z", "shape": [8], "dtype": "float32", "quantization": {"dtype": "uint8"}}]}])");
  EXPECT_EQ(ErrorOf(path),
            path + ": weight 'z': uint8 quantization needs numeric 'scale' and 'min'");
}

TEST_F(TfjsWeightsTest, NegativeOverflowingShapesAndDuplicates) {
  WriteBytes("w.bin", std::vector<unsigned char>(8, 0));
  std::string path = WriteModel(R"([{"paths": ["w.bin"], "weights": [
      {"name": "n", "shape": [2, -1], "dtype": "float32"}]}])");
  EXPECT_EQ(ErrorOf(path), path +
                               ": weight 'n' (byte offset 0 of w.bin: 8 bytes): shape [2,-1] has a "
                               "negative or non-integer dimension");
  path = WriteModel(R"([{"paths": ["w.bin"], "weights": [
      {"name": "n", "shape": [2.5], "dtype": "float32"}]}])");
  EXPECT_NE(ErrorOf(path).find("weight 'n'"), std::string::npos);
  // 2^62 * 2^62 * 4 bytes would overflow size_t: the count is bounded by the 8 bytes present.
  path = WriteModel(R"([{"paths": ["w.bin"], "weights": [
      {"name": "big", "shape": [4611686018427387904, 4611686018427387904], "dtype": "float32"}]}])");
  EXPECT_EQ(ErrorOf(path),
            path +
                ": weight 'big' (byte offset 0 of w.bin: 8 bytes): shape "
                "[4611686018427387904,4611686018427387904] needs more than the 8 "
                "bytes left in its shards (4 per element; too short for the manifest)");
  path = WriteModel(R"([{"paths": ["w.bin"], "weights": [
      {"name": "d", "shape": [1], "dtype": "float32"}, {"name": "d", "shape": [1], "dtype": "float32"}]}])");
  EXPECT_EQ(ErrorOf(path), path + ": weight 'd': duplicate name in the manifest");
}

}  // namespace
}  // namespace skysweep::detect
