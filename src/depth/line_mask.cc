// LSD line mask (line_mask.h).
#include "line_mask.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "line_segments.h"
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
  const ImageView<const std::uint8_t> crop(gray.Row(y0) + x0, x1 - x0, y1 - y0, 1, gray.stride);
  const std::vector<LineSegment> lines = DetectLineSegments(crop);
  // Segment coordinates are in the crop's pixel-index frame (centre of pixel i at i).
  cv::Mat m(rect.height(), rect.width(), CV_8UC1, mask->data());
  const cv::Point shift(x0 - rect.x0, y0 - rect.y0);
  int used = 0;
  for (const LineSegment& l : lines) {
    const double length = std::hypot(l.x2 - l.x1, l.y2 - l.y1);
    if (length < min_length) continue;
    cv::line(m, cv::Point(cvRound(l.x1), cvRound(l.y1)) + shift,
             cv::Point(cvRound(l.x2), cvRound(l.y2)) + shift, cv::Scalar(255), line_width,
             cv::LINE_8);
    ++used;
  }
  SKYSWEEP_LOG(kDebug) << "depth: LSD found " << lines.size() << " segments, " << used << " used";
}

}  // namespace skysweep::depth
