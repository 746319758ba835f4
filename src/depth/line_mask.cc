// LSD line mask (line_mask.h).
#include "line_mask.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "skysweep/core/error.h"
#include "skysweep/core/logging.h"

namespace skysweep::depth {

void LineMask(ImageView<const std::uint8_t> gray, const PixelRect& rect, double min_length,
              int line_width, std::vector<std::uint8_t>* mask) {
  SKYSWEEP_CHECK(gray.channels == 1 && !rect.empty() && rect.x0 >= 0 && rect.y0 >= 0 &&
                 rect.x1 <= gray.width && rect.y1 <= gray.height)
      << "line mask rect outside the image";
  mask->assign(static_cast<std::size_t>(rect.width()) * rect.height(), 0);
  const int x0 = std::max(0, rect.x0 - kLineMaskMargin);
  const int y0 = std::max(0, rect.y0 - kLineMaskMargin);
  const int x1 = std::min(gray.width, rect.x1 + kLineMaskMargin);
  const int y1 = std::min(gray.height, rect.y1 + kLineMaskMargin);
  const cv::Mat image(gray.height, gray.width, CV_8UC1, const_cast<std::uint8_t*>(gray.data),
                      static_cast<std::size_t>(gray.stride));
  const cv::Mat crop = image(cv::Rect(x0, y0, x1 - x0, y1 - y0)).clone();
  cv::Ptr<cv::LineSegmentDetector> lsd = cv::createLineSegmentDetector(cv::LSD_REFINE_STD);
  std::vector<cv::Vec4f> lines;
  lsd->detect(crop, lines);
  // Segment coordinates are in the crop's pixel-index frame (centre of pixel i at i).
  cv::Mat m(rect.height(), rect.width(), CV_8UC1, mask->data());
  const cv::Point shift(x0 - rect.x0, y0 - rect.y0);
  int used = 0;
  for (const cv::Vec4f& l : lines) {
    const double length = std::hypot(l[2] - l[0], l[3] - l[1]);
    if (length < min_length) continue;
    cv::line(m, cv::Point(cvRound(l[0]), cvRound(l[1])) + shift,
             cv::Point(cvRound(l[2]), cvRound(l[3])) + shift, cv::Scalar(255), line_width,
             cv::LINE_8);
    ++used;
  }
  SKYSWEEP_LOG(kDebug) << "depth: LSD found " << lines.size() << " segments, " << used << " used";
}

}  // namespace skysweep::depth
