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

namespace skysweep::depth {
namespace {

const std::string kDir = std::string(SKYSWEEP_SHARED_DATA_DIR) + "/tsukuba-5view";
constexpr double kF = 400.0, kB = 1.0;  // arbitrary focal length and grid step (z = f b / delta)

ImageU8 ToImage(const cv::Mat& bgr) {
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  ImageU8 img(rgb.cols, rgb.rows, 3);
  for (int y = 0; y < rgb.rows; ++y) std::memcpy(img.Row(y), rgb.ptr(y), rgb.cols * 3);
  return img;
}

BundleView View(int col, ImageU8* image) {
  const cv::Mat bgr = cv::imread(kDir + "/scene1.row3.col" + std::to_string(col) + ".ppm");
  EXPECT_FALSE(bgr.empty());
  BundleView v;
  v.name = "col" + std::to_string(col);
  *image = ToImage(bgr);
  v.image = image->view();
  v.camera = Camera::FromIntrinsics(kF, kF, bgr.cols / 2.0, bgr.rows / 2.0, bgr.cols, bgr.rows,
                                    Matrix3d::Identity(), Vector3d((col - 3) * kB, 0, 0));
  return v;
}

// Bad-pixel rate of a widest-pair disparity map (NaN / <= 0 = missing) against GT (2 * gray / 16).
double BadRate(const cv::Mat& disp2, const cv::Mat& gt_gray, double* coverage = nullptr) {
  long long bad = 0, total = 0, valid = 0;
  for (int y = 10; y < gt_gray.rows - 10; ++y) {
    for (int x = 10; x < gt_gray.cols - 10; ++x) {
      const int g = gt_gray.at<std::uint8_t>(y, x);
      if (g == 0) continue;
      ++total;
      const float d = disp2.at<float>(y, x);
      if (!(d > 0)) {
        ++bad;
        continue;
      }
      ++valid;
      if (std::abs(d - 2.0 * g / 16.0) > 1.0) ++bad;
    }
  }
  if (coverage) *coverage = static_cast<double>(valid) / total;
  return static_cast<double>(bad) / total;
}

TEST(Tsukuba, BetterThanStereoSgbmHhOnWidestPair) {
  if (!std::filesystem::exists(kDir + "/truedisp.row3.col3.pgm")) {
    GTEST_SKIP() << "shared data " << kDir << " is absent";
  }
  const cv::Mat gt = cv::imread(kDir + "/truedisp.row3.col3.pgm", cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(gt.empty());
  std::array<ImageU8, 5> images;  // the pixels of the bundle's views
  Bundle b;
  b.reference = View(3, &images[0]);
  b.matching = {View(1, &images[1]), View(2, &images[2]), View(4, &images[3]), View(5, &images[4])};

  DepthOptions o;
  o.scale = 1.0;
  // Disparity per grid step in [1, 17] px, 128 planes uniform in disparity (inverse depth).
  o.min_depth = kF * kB / 17.0;
  o.max_depth = kF * kB / 1.0;
  o.plane_sets = {PlaneSet{{0, 0, -1}, 128}};
  const DepthResult r = EstimateDepth(b, {}, o);
  cv::Mat ours(gt.rows, gt.cols, CV_32F);
  for (int y = 0; y < gt.rows; ++y)
    for (int x = 0; x < gt.cols; ++x) {
      const float z = r.depth(x, y);
      ours.at<float>(y, x) = z > 0 ? static_cast<float>(2.0 * kF * kB / z) : 0.0f;
    }

  // Peer: StereoSGBM MODE_HH (8 paths), col3 (left) - col5 (right), dense (no post-filters).
  const cv::Mat left = cv::imread(kDir + "/scene1.row3.col3.ppm");
  const cv::Mat right = cv::imread(kDir + "/scene1.row3.col5.ppm");
  const int block = 5, cn = 3;
  cv::Ptr<cv::StereoSGBM> sgbm =
      cv::StereoSGBM::create(0, 32, block, 8 * cn * block * block, 32 * cn * block * block, -1, 0,
                             0, 0, 0, cv::StereoSGBM::MODE_HH);
  cv::Mat disp16, peer;
  sgbm->compute(left, right, disp16);
  disp16.convertTo(peer, CV_32F, 1.0 / 16.0);

  double cov_ours = 0, cov_peer = 0;
  const double bad_ours = BadRate(ours, gt, &cov_ours);
  const double bad_peer = BadRate(peer, gt, &cov_peer);
  std::printf(
      "tsukuba bad-pixel rate (>1 px of col3-col5 disparity, missing = bad): skysweep %.4f "
      "(coverage %.3f), StereoSGBM MODE_HH %.4f (coverage %.3f)\n",
      bad_ours, cov_ours, bad_peer, cov_peer);
  EXPECT_LT(bad_ours, bad_peer);
  EXPECT_LT(bad_ours, 0.15);  // measured 0.123; a broken engine is far above this
}

}  // namespace
}  // namespace skysweep::depth
