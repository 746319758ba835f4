// Precision-recall curve plots drawn with OpenCV: axes, grid, one or several curves, AP in the
// title (one curve) or in a legend (several).
#include <cstdio>
#include <opencv2/imgproc.hpp>

#include "skysweep/core/error.h"
#include "skysweep/detect/training.h"

namespace skysweep::detect {
namespace {

// RGB colours (the image is RGB): red, blue, green, orange, purple, brown, teal, grey.
const cv::Scalar kColours[] = {{200, 40, 40},  {40, 80, 200}, {30, 150, 60},  {230, 140, 20},
                               {140, 60, 170}, {120, 80, 40}, {20, 150, 150}, {110, 110, 110}};
constexpr int kLeft = 60, kRight = 20, kTop = 40, kBottom = 50;

struct Axes {
  int width, height;
  cv::Point At(double recall, double precision) const {
    const int pw = width - kLeft - kRight, ph = height - kTop - kBottom;
    return cv::Point(kLeft + static_cast<int>(recall * pw + 0.5),
                     kTop + static_cast<int>((1.0 - precision) * ph + 0.5));
  }
};

void DrawAxes(cv::Mat& m, const Axes& ax) {
  m.setTo(cv::Scalar(255, 255, 255));
  for (int k = 0; k <= 10; ++k) {
    const double v = k / 10.0;
    cv::line(m, ax.At(v, 0), ax.At(v, 1), cv::Scalar(225, 225, 225), 1);
    cv::line(m, ax.At(0, v), ax.At(1, v), cv::Scalar(225, 225, 225), 1);
    char buf[16];
    std::snprintf(buf, sizeof(buf), "%.1f", v);
    cv::putText(m, buf, ax.At(v, 0) + cv::Point(-10, 20), cv::FONT_HERSHEY_SIMPLEX, 0.4,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    cv::putText(m, buf, ax.At(0, v) + cv::Point(-35, 4), cv::FONT_HERSHEY_SIMPLEX, 0.4,
                cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  cv::rectangle(m, ax.At(0, 1), ax.At(1, 0), cv::Scalar(0, 0, 0), 1);
  const int pw = ax.width - kLeft - kRight;
  cv::putText(m, "recall", cv::Point(kLeft + pw / 2 - 20, ax.height - 12), cv::FONT_HERSHEY_SIMPLEX,
              0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::putText(m, "precision", cv::Point(5, kTop - 8), cv::FONT_HERSHEY_SIMPLEX, 0.5,
              cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
}

void DrawCurve(cv::Mat& m, const Axes& ax, const PrecisionRecall& pr, const cv::Scalar& colour) {
  std::vector<cv::Point> pts;
  if (!pr.recall.empty()) pts.push_back(ax.At(0, pr.precision.front()));
  for (std::size_t i = 0; i < pr.recall.size(); ++i)
    pts.push_back(ax.At(pr.recall[i], pr.precision[i]));
  if (pts.size() >= 2) cv::polylines(m, pts, false, colour, 2, cv::LINE_AA);
}

}  // namespace

ImageU8 DrawPrCurve(const PrecisionRecall& pr, const std::string& title, double ap50, int width,
                    int height) {
  ImageU8 out(width, height, 3);
  cv::Mat m(height, width, CV_8UC3, out.data(), out.stride());
  const Axes ax{width, height};
  DrawAxes(m, ax);
  DrawCurve(m, ax, pr, kColours[0]);
  char buf[256];
  std::snprintf(buf, sizeof(buf), "%s  AP50 = %.3f", title.c_str(), ap50);
  cv::putText(m, buf, cv::Point(kLeft, 25), cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(0, 0, 0), 1,
              cv::LINE_AA);
  return out;
}

ImageU8 DrawPrCurves(const std::vector<PrSeries>& series, const std::string& title, int width,
                     int height) {
  constexpr std::size_t kMaxCurves = sizeof(kColours) / sizeof(kColours[0]);
  SKYSWEEP_REQUIRE(!series.empty() && series.size() <= kMaxCurves)
      << "a PR plot takes 1 to " << kMaxCurves << " curves, got " << series.size();
  ImageU8 out(width, height, 3);
  cv::Mat m(height, width, CV_8UC3, out.data(), out.stride());
  const Axes ax{width, height};
  DrawAxes(m, ax);
  cv::putText(m, title, cv::Point(kLeft, 25), cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(0, 0, 0),
              1, cv::LINE_AA);
  // Legend in the lower left of the plot area, where PR curves rarely run.
  const cv::Point legend =
      ax.At(0, 0) + cv::Point(10, -12 - 18 * static_cast<int>(series.size() - 1));
  for (std::size_t i = 0; i < series.size(); ++i) {
    DrawCurve(m, ax, series[i].pr, kColours[i]);
    const cv::Point at = legend + cv::Point(0, 18 * static_cast<int>(i));
    cv::line(m, at + cv::Point(0, -4), at + cv::Point(22, -4), kColours[i], 3, cv::LINE_AA);
    char buf[256];
    std::snprintf(buf, sizeof(buf), "%s  AP50 = %.3f", series[i].label.c_str(),
                  AllPointAp(series[i].pr.recall, series[i].pr.precision));
    cv::putText(m, buf, at + cv::Point(28, 0), cv::FONT_HERSHEY_SIMPLEX, 0.45, cv::Scalar(0, 0, 0),
                1, cv::LINE_AA);
  }
  return out;
}

}  // namespace skysweep::detect
