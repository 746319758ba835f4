// Soft-NMS (linear, Gaussian, hard) against hand-computed scores, its options' validation, and the
// hard NMS of the detector's sorted proposals.
#include "skysweep/detect/soft_nms.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "detect_test_util.h"
#include "skysweep/core/error.h"

namespace skysweep::detect {
namespace {
using ::skysweep::detect::testing::R;

// Three boxes: B (0.8) overlaps A (0.9) with IoU 50/150 = 1/3 >= 0.3; C is disjoint.
TEST(SoftNmsTest, LinearHandComputed) {
  std::vector<Roi> boxes = {R(0, 0, 10, 10, 0.9f), R(5, 0, 15, 10, 0.8f),
                            R(100, 100, 110, 110, 0.7f)};
  const auto out = SoftNms(boxes, SoftNmsOptions{});
  ASSERT_EQ(out.size(), 3u);
  EXPECT_FLOAT_EQ(out[0].score, 0.9f);
  EXPECT_FLOAT_EQ(out[1].score, 0.7f);  // C untouched
  // B: 0.8 * (1 - 1/3) = 0.5333
  EXPECT_NEAR(out[2].score, 0.8 * (2.0 / 3.0), 1e-6);
  EXPECT_DOUBLE_EQ(out[2].x0, 5);
}

TEST(SoftNmsTest, LinearBelowThresholdUntouchedAndCascade) {
  // IoU(A, B) = 20/180 = 0.111 < 0.3: unchanged. IoU(A, C) = 1 (same box): C -> 0 -> dropped.
  std::vector<Roi> boxes = {R(0, 0, 10, 10, 0.9f), R(8, 0, 18, 10, 0.6f), R(0, 0, 10, 10, 0.5f)};
  const auto out = SoftNms(boxes, SoftNmsOptions{});
  ASSERT_EQ(out.size(), 2u);
  EXPECT_FLOAT_EQ(out[1].score, 0.6f);
}

TEST(SoftNmsTest, GaussianAndHard) {
  std::vector<Roi> boxes = {R(0, 0, 10, 10, 0.9f), R(5, 0, 15, 10, 0.8f)};
  SoftNmsOptions g;
  g.method = NmsMethod::kGaussian;
  g.sigma = 0.5;
  auto out = SoftNms(boxes, g);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_NEAR(out[1].score, 0.8 * std::exp(-(1.0 / 9.0) / 0.5), 1e-6);
  SoftNmsOptions h;
  h.method = NmsMethod::kHard;
  out = SoftNms(boxes, h);
  ASSERT_EQ(out.size(), 1u);
  h.iou_threshold = 0.5;
  EXPECT_EQ(SoftNms(boxes, h).size(), 2u);
  EXPECT_EQ(NmsMethodFromString("gaussian"), NmsMethod::kGaussian);
  EXPECT_THROW(NmsMethodFromString("x"), InputError);
  SoftNmsOptions bad;
  bad.iou_threshold = 0;
  EXPECT_EQ(bad.Validate().field, "iou_threshold");
  EXPECT_EQ(bad.Validate().detail, "= 0 must be in (0, 1]");
  try {
    SoftNms(boxes, bad);
    ADD_FAILURE() << "iou_threshold 0 accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "nms.iou_threshold");
  }
}

TEST(HardNmsSortedTest, Basic) {
  const float b[] = {0, 0, 10, 10, 1, 0, 11, 10, 20, 20, 30, 30, 0, 0, 10, 9};
  const auto keep = HardNmsSorted(b, 4, 0.7f, 0);
  EXPECT_EQ(keep, (std::vector<int>{0, 2}));
  EXPECT_EQ(HardNmsSorted(b, 4, 0.7f, 1), (std::vector<int>{0}));
}

}  // namespace
}  // namespace skysweep::detect
