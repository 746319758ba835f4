// Test and evaluation data (depth_tsukuba_test.cc, eval/depth_accuracy.cc): the Tsukuba 5-view set
// of the shared data (tsukuba-5view: scene1.row3.col1..5 and the hand-labelled disparity of col3)
// as a bundle for the depth engine, the engine options both run, and the peer, OpenCV StereoSGBM
// MODE_HH on the widest pair col3-col5. The views are horizontally aligned, one grid step
// kTsukubaB apart, with the arbitrary focal length kTsukubaF: z = f b / delta.
#pragma once

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

#include "depth_test_scene.h"
#include "skysweep/core/error.h"
#include "skysweep/depth/depth_engine.h"

namespace skysweep::depth::testing {

constexpr double kTsukubaF = 400.0, kTsukubaB = 1.0;

inline std::string TsukubaDir() { return std::string(SKYSWEEP_SHARED_DATA_DIR) + "/tsukuba-5view"; }

inline std::string TsukubaGroundTruthPath() { return TsukubaDir() + "/truedisp.row3.col3.pgm"; }

// The image of column `col` (1..5), BGR as OpenCV reads it.
inline cv::Mat ReadTsukubaImage(int col) {
  const std::string path = TsukubaDir() + "/scene1.row3.col" + std::to_string(col) + ".ppm";
  const cv::Mat bgr = cv::imread(path);
  SKYSWEEP_CHECK(!bgr.empty()) << "cannot read " << path;
  return bgr;
}

// Column `col` as a view named "col<col>" with its RGB pixels in *image, the camera centre at
// x = (col - 3) * kTsukubaB.
inline BundleView TsukubaView(int col, ImageU8* image) {
  const cv::Mat bgr = ReadTsukubaImage(col);
  cv::Mat rgb;
  cv::cvtColor(bgr, rgb, cv::COLOR_BGR2RGB);
  *image = ImageU8(rgb.cols, rgb.rows, 3);
  for (int y = 0; y < rgb.rows; ++y) std::memcpy(image->Row(y), rgb.ptr(y), rgb.cols * 3);
  BundleView v;
  v.name = "col" + std::to_string(col);
  v.image = image->view();
  v.camera =
      Camera::FromIntrinsics(kTsukubaF, kTsukubaF, bgr.cols / 2.0, bgr.rows / 2.0, bgr.cols,
                             bgr.rows, Matrix3d::Identity(), Vector3d((col - 3) * kTsukubaB, 0, 0));
  return v;
}

// Reference col3, matching col1, col2, col4, col5.
inline OwnedBundle TsukubaBundle() {
  OwnedBundle b;
  b.bundle.reference = TsukubaView(3, &b.images[0]);
  b.bundle.matching = {TsukubaView(1, &b.images[1]), TsukubaView(2, &b.images[2]),
                       TsukubaView(4, &b.images[3]), TsukubaView(5, &b.images[4])};
  return b;
}

// Scale 1; disparity per grid step in [1, 17] px, 128 planes uniform in disparity (inverse depth).
inline DepthOptions TsukubaOptions() {
  DepthOptions o;
  o.scale = 1.0;
  o.min_depth = kTsukubaF * kTsukubaB / 17.0;
  o.max_depth = kTsukubaF * kTsukubaB / 1.0;
  o.plane_sets = {PlaneSet{{0, 0, -1}, 128}};
  return o;
}

// A depth map as disparity of the widest pair col3-col5 (2 f b / z; 0 where depth is missing).
inline cv::Mat TsukubaWidestPairDisparity(const ImageF32& depth) {
  cv::Mat disp(depth.height(), depth.width(), CV_32F);
  for (int y = 0; y < depth.height(); ++y)
    for (int x = 0; x < depth.width(); ++x) {
      const float z = depth(x, y);
      disp.at<float>(y, x) = z > 0 ? static_cast<float>(2.0 * kTsukubaF * kTsukubaB / z) : 0.0f;
    }
  return disp;
}

// The pixels the accuracy figures count: a 10-px border and unknown ground truth (gray 0)
// excluded. visit(x, y, gt) with the widest pair's true disparity gt = 2 * gray / 16 (px).
template <typename Visit>
inline void ForEachTsukubaEvaluatedPixel(const cv::Mat& gt_gray, const Visit& visit) {
  for (int y = 10; y < gt_gray.rows - 10; ++y) {
    for (int x = 10; x < gt_gray.cols - 10; ++x) {
      const int g = gt_gray.at<std::uint8_t>(y, x);
      if (g != 0) visit(x, y, 2.0 * g / 16.0);
    }
  }
}

// The peer: StereoSGBM MODE_HH (8 paths), col3 (left) - col5 (right), 32 disparities, block 5,
// dense (no post-filters); disparity in pixels (negative where it has none).
inline cv::Mat TsukubaStereoSgbmDisparity() {
  const cv::Mat left = ReadTsukubaImage(3);
  const cv::Mat right = ReadTsukubaImage(5);
  const int block = 5, cn = 3;
  cv::Ptr<cv::StereoSGBM> sgbm =
      cv::StereoSGBM::create(0, 32, block, 8 * cn * block * block, 32 * cn * block * block, -1, 0,
                             0, 0, 0, cv::StereoSGBM::MODE_HH);
  cv::Mat disp16, disp;
  sgbm->compute(left, right, disp16);
  disp16.convertTo(disp, CV_32F, 1.0 / 16.0);
  return disp;
}

}  // namespace skysweep::depth::testing
