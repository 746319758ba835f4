// LSD (line_segments.h) against OpenCV's cv::LineSegmentDetector (LSD_REFINE_STD, the defaults)
// on the shared data's real images: with OpenCV's seed order the same segments; with the
// counting-sort order the same line pixels up to the few regions that compete for a pixel.
#include "line_segments.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <string>

namespace skysweep::depth {
namespace {

const std::string kData = SKYSWEEP_SHARED_DATA_DIR;

// Gray test images: a Tsukuba view (384x288) and a Herz-Jesu view at 960x540 (the depth
// benchmark's frame size); empty when the shared data is absent.
std::vector<cv::Mat> TestImages() {
  std::vector<cv::Mat> images;
  const cv::Mat tsukuba =
      cv::imread(kData + "/tsukuba-5view/scene1.row3.col3.ppm", cv::IMREAD_GRAYSCALE);
  if (!tsukuba.empty()) images.push_back(tsukuba);
  const cv::Mat herzjesu = cv::imread(kData + "/herzjesu-p8/images/0003.jpg", cv::IMREAD_GRAYSCALE);
  if (!herzjesu.empty()) {
    cv::Mat small;
    cv::resize(herzjesu, small, cv::Size(960, 640), 0, 0, cv::INTER_AREA);
    images.push_back(small(cv::Rect(0, 50, 960, 540)).clone());
  }
  return images;
}

ImageView<const std::uint8_t> View(const cv::Mat& m) {
  return ImageView<const std::uint8_t>(m.data, m.cols, m.rows, 1,
                                       static_cast<std::ptrdiff_t>(m.step));
}

std::vector<cv::Vec4f> OpenCvSegments(const cv::Mat& gray) {
  std::vector<cv::Vec4f> lines;
  cv::createLineSegmentDetector(cv::LSD_REFINE_STD)->detect(gray, lines);
  return lines;
}

cv::Mat Draw(const cv::Size& size, const std::vector<cv::Vec4f>& lines) {
  cv::Mat m = cv::Mat::zeros(size, CV_8UC1);
  for (const cv::Vec4f& l : lines)
    cv::line(m, cv::Point(cvRound(l[0]), cvRound(l[1])), cv::Point(cvRound(l[2]), cvRound(l[3])),
             cv::Scalar(255));
  return m;
}

std::vector<cv::Vec4f> AsVec4f(const std::vector<LineSegment>& segments) {
  std::vector<cv::Vec4f> v;
  for (const LineSegment& s : segments) v.emplace_back(s.x1, s.y1, s.x2, s.y2);
  return v;
}

TEST(LineSegmentsTest, OpenCvSeedOrderGivesOpenCvsSegments) {
  const std::vector<cv::Mat> images = TestImages();
  if (images.empty()) GTEST_SKIP() << "shared data absent";
  for (const cv::Mat& gray : images) {
    const std::vector<cv::Vec4f> want = OpenCvSegments(gray);
    const std::vector<cv::Vec4f> got = AsVec4f(DetectLineSegments(View(gray), SeedOrder::kOpenCv));
    ASSERT_GT(want.size(), 100u);
    ASSERT_EQ(got.size(), want.size()) << gray.cols << "x" << gray.rows;
    for (std::size_t i = 0; i < want.size(); ++i)
      for (int k = 0; k < 4; ++k) ASSERT_NEAR(got[i][k], want[i][k], 1e-3) << "segment " << i;
  }
}

TEST(LineSegmentsTest, BinnedSeedOrderMarksTheSameLinePixels) {
  const std::vector<cv::Mat> images = TestImages();
  if (images.empty()) GTEST_SKIP() << "shared data absent";
  for (const cv::Mat& gray : images) {
    const cv::Mat want = Draw(gray.size(), OpenCvSegments(gray));
    const cv::Mat got = Draw(gray.size(), AsVec4f(DetectLineSegments(View(gray))));
    const double both = cv::countNonZero(want & got), either = cv::countNonZero(want | got);
    EXPECT_GT(both / either, 0.9) << gray.cols << "x" << gray.rows;
  }
}

TEST(LineSegmentsTest, FlatAndTinyImagesGiveNoSegments) {
  cv::Mat flat(40, 50, CV_8UC1, cv::Scalar(90));
  EXPECT_TRUE(DetectLineSegments(View(flat)).empty());
  cv::Mat tiny(1, 1, CV_8UC1, cv::Scalar(5));
  EXPECT_TRUE(DetectLineSegments(View(tiny)).empty());
  // One vertical step edge: one segment along it, from near the top to near the bottom.
  cv::Mat step(60, 80, CV_8UC1, cv::Scalar(40));
  step(cv::Rect(40, 0, 40, 60)).setTo(200);
  const std::vector<LineSegment> s = DetectLineSegments(View(step));
  ASSERT_EQ(s.size(), 1u);
  EXPECT_NEAR(0.5f * (s[0].x1 + s[0].x2), 39.5f, 1.0f);
  EXPECT_GT(std::abs(s[0].y2 - s[0].y1), 50.0f);
}

}  // namespace
}  // namespace skysweep::depth
