// Precision-recall curve plot drawn with OpenCV (axes, grid, curve, AP in the title).
#include <cstdio>

#include <opencv2/imgproc.hpp>

#include "skysweep/detect/training.h"

namespace skysweep::detect {

ImageU8 DrawPrCurve(const PrecisionRecall& pr, const std::string& title, double ap50, int width, int height) {
  ImageU8 out(width, height, 3);
  cv::Mat m(height, width, CV_8UC3, out.data(), out.stride());
  m.setTo(cv::Scalar(255, 255, 255));
  const int l = 60, r = 20, t = 40, b = 50;
  const int pw = width - l - r, ph = height - t - b;
  auto px = [&](double rec, double prec) {
    return cv::Point(l + static_cast<int>(rec * pw + 0.5), t + static_cast<int>((1.0 - prec) * ph + 0.5));
  };
  for (int k = 0; k <= 10; ++k) {
    const double v = k / 10.0;
    cv::line(m, px(v, 0), px(v, 1), cv::Scalar(225, 225, 225), 1);
    cv::line(m, px(0, v), px(1, v), cv::Scalar(225, 225, 225), 1);
    char buf[16];
    std::snprintf(buf, sizeof(buf), "%.1f", v);
    cv::putText(m, buf, px(v, 0) + cv::Point(-10, 20), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
    cv::putText(m, buf, px(0, v) + cv::Point(-35, 4), cv::FONT_HERSHEY_SIMPLEX, 0.4, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  }
  cv::rectangle(m, px(0, 1), px(1, 0), cv::Scalar(0, 0, 0), 1);
  std::vector<cv::Point> pts;
  if (!pr.recall.empty()) pts.push_back(px(0, pr.precision.front()));
  for (std::size_t i = 0; i < pr.recall.size(); ++i) pts.push_back(px(pr.recall[i], pr.precision[i]));
  if (pts.size() >= 2) cv::polylines(m, pts, false, cv::Scalar(200, 40, 40), 2, cv::LINE_AA);  // RGB: red
  char buf[256];
  std::snprintf(buf, sizeof(buf), "%s  AP50 = %.3f", title.c_str(), ap50);
  cv::putText(m, buf, cv::Point(l, 25), cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::putText(m, "recall", cv::Point(l + pw / 2 - 20, height - 12), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  cv::putText(m, "precision", cv::Point(5, t - 8), cv::FONT_HERSHEY_SIMPLEX, 0.5, cv::Scalar(0, 0, 0), 1, cv::LINE_AA);
  return out;
}

}  // namespace skysweep::detect
