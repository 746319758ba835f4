// Reads the real pretrained MobileNetV3 CenterNet weights (scripts/fetch-pretrained.sh puts them in
// $SKYSWEEP_PRETRAINED_DIR or <source>/.cache/pretrained) and checks facts known from the file.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "skysweep/detect/tfjs_weights.h"

namespace skysweep::detect {
namespace {
namespace fs = std::filesystem;

std::string CenternetModelJson() {
  const char* env = std::getenv("SKYSWEEP_PRETRAINED_DIR");
  const fs::path cache = env != nullptr && *env != '\0'
                             ? fs::path(env)
                             : fs::path(SKYSWEEP_SOURCE_DIR) / ".cache/pretrained";
  return (cache / "mobilenetv3_centernet" / "model.json").string();
}

TEST(TfjsWeightsDataTest, CenternetMobilenetV3) {
  const std::string path = CenternetModelJson();
  if (!fs::is_regular_file(path)) {
    GTEST_SKIP() << path << " absent (run scripts/fetch-pretrained.sh)";
  }
  const TfjsWeights weights = ReadTfjsWeights(path);
  EXPECT_EQ(weights.tensors.size(), 267u);
  const TfjsTensor& stem = weights.Get("tower_0/MobilenetV3/Conv/Conv2D_weights");
  EXPECT_EQ(stem.shape, (std::vector<int64_t>{3, 3, 3, 16}));  // HWIO
  EXPECT_EQ(stem.values.size(), 3u * 3 * 3 * 16);
  EXPECT_EQ(stem.dtype, "float32");
  // First values of the stem kernel and the totals, as Python's struct ('<e', '<i') decodes them.
  EXPECT_EQ(stem.values[0], 0.0093231201171875f);
  EXPECT_EQ(stem.values[1], -0.0018930435180664062f);
  EXPECT_EQ(stem.values[2], 0.005702972412109375f);
  const TfjsTensor& c = weights.Get("tower_0/MobilenetV3/Conv/hard_swish/mul_1/y");
  EXPECT_TRUE(c.shape.empty());
  ASSERT_EQ(c.values.size(), 1u);
  EXPECT_NEAR(c.values[0], 0.16662598, 1e-7);  // 1/6 as float16
  std::size_t elements = 0;
  double sum_abs = 0;
  for (const TfjsTensor& t : weights.tensors) {
    elements += t.values.size();
    for (float v : t.values) sum_abs += std::abs(static_cast<double>(v));
  }
  EXPECT_EQ(elements, 2015065u);
  EXPECT_NEAR(sum_abs, 341934.4969346523, 1e-3);
}

}  // namespace
}  // namespace skysweep::detect
