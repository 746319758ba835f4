// Tsukuba 5-view accuracy (label data): the engine on the five horizontally aligned views
// (ref = col3) against the hand-labelled disparity, compared in the same run with OpenCV
// StereoSGBM MODE_HH on the widest pair col3-col5. Metric: bad pixels = |error| > 1 px of the
// widest pair's disparity (2 grid steps), 10-px border and unknown GT excluded, missing = bad.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "skysweep/depth/depth_engine.h"
#include "tsukuba_test_data.h"

namespace skysweep::depth {
namespace {

// Bad-pixel rate of a widest-pair disparity map (NaN / <= 0 = missing) against GT (2 * gray / 16).
double BadRate(const cv::Mat& disp2, const cv::Mat& gt_gray, double* coverage = nullptr) {
  long long bad = 0, total = 0, valid = 0;
  testing::ForEachTsukubaEvaluatedPixel(gt_gray, [&](int x, int y, double gt) {
    ++total;
    const float d = disp2.at<float>(y, x);
    if (!(d > 0)) {
      ++bad;
      return;
    }
    ++valid;
    if (std::abs(d - gt) > 1.0) ++bad;
  });
  if (coverage) *coverage = static_cast<double>(valid) / total;
  return static_cast<double>(bad) / total;
}

// The default (coarse-to-fine) sweep and the exact one both beat StereoSGBM MODE_HH, and the
// default loses at most 10 % relative bad-1 against the exact sweep.
TEST(DepthTsukubaTest, BetterThanStereoSgbmHhOnWidestPair) {
  if (!std::filesystem::exists(testing::TsukubaGroundTruthPath())) {
    GTEST_SKIP() << "shared data " << testing::TsukubaDir() << " is absent";
  }
  const cv::Mat gt = cv::imread(testing::TsukubaGroundTruthPath(), cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(gt.empty());
  const testing::OwnedBundle b = testing::TsukubaBundle();
  DepthOptions exact_options = testing::TsukubaOptions();
  ASSERT_TRUE(exact_options.coarse_to_fine);  // the default
  exact_options.coarse_to_fine = false;
  const DepthResult r = EstimateDepth(b.bundle, {}, testing::TsukubaOptions());
  const DepthResult exact = EstimateDepth(b.bundle, {}, exact_options);
  const cv::Mat ours = testing::TsukubaWidestPairDisparity(r.depth);
  const cv::Mat ours_exact = testing::TsukubaWidestPairDisparity(exact.depth);
  const cv::Mat peer = testing::TsukubaStereoSgbmDisparity();

  double cov_ours = 0, cov_exact = 0, cov_peer = 0;
  const double bad_ours = BadRate(ours, gt, &cov_ours);
  const double bad_exact = BadRate(ours_exact, gt, &cov_exact);
  const double bad_peer = BadRate(peer, gt, &cov_peer);
  std::printf(
      "tsukuba bad-pixel rate (>1 px of col3-col5 disparity, missing = bad): skysweep %.4f "
      "(coverage %.3f), exact sweep %.4f (coverage %.3f), StereoSGBM MODE_HH %.4f (coverage "
      "%.3f)\n",
      bad_ours, cov_ours, bad_exact, cov_exact, bad_peer, cov_peer);
  EXPECT_LT(bad_exact, bad_peer);
  EXPECT_LT(bad_exact, 0.15);  // measured 0.123; a broken engine is far above this
  EXPECT_LT(bad_ours, bad_peer);
  EXPECT_LE(bad_ours, 1.10 * bad_exact);  // measured 0.130
}

}  // namespace
}  // namespace skysweep::depth
