// Outline rasterisation (an exact pixel-centre scanline fill) and tracing (cv::findContours on the
// mask upsampled 2x), see roi_mask.h.
#include "skysweep/io/roi_mask.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>

#include "opencv_image.h"
#include "skysweep/core/error.h"

namespace skysweep {
namespace {

// Even-odd scanline fill of one polygon: on each row, the pixels whose centre lies between an odd
// crossing and the next one (a centre exactly on an edge belongs to the right / lower pixel run).
void FillPolygon(const Polygon& polygon, const MaskGrid& g, std::uint8_t value, ImageU8* mask) {
  const std::size_t n = polygon.size();
  if (n < 3) return;
  std::vector<double> u(n), v(n);
  double v_min = std::numeric_limits<double>::infinity(), v_max = -v_min;
  for (std::size_t k = 0; k < n; ++k) {
    u[k] = (polygon[k][0] - g.x0) / g.sx;
    v[k] = (polygon[k][1] - g.y0) / g.sy;
    v_min = std::min(v_min, v[k]);
    v_max = std::max(v_max, v[k]);
  }
  const int w = mask->width(), h = mask->height();
  // Rows whose centre j + 0.5 lies in [v_min, v_max]; computed in double so that far vertices
  // cannot overflow the int conversion.
  const int j0 = static_cast<int>(std::clamp(std::ceil(v_min - 0.5), 0.0, static_cast<double>(h)));
  const int j1 =
      static_cast<int>(std::clamp(std::floor(v_max - 0.5) + 1, 0.0, static_cast<double>(h)));
  std::vector<double> crossings;
  for (int j = j0; j < j1; ++j) {
    const double c = j + 0.5;
    crossings.clear();
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t l = k + 1 == n ? 0 : k + 1;
      if ((v[k] <= c) == (v[l] <= c)) continue;  // half-open rule: no double-counted vertex
      crossings.push_back(u[k] + (c - v[k]) * (u[l] - u[k]) / (v[l] - v[k]));
    }
    std::sort(crossings.begin(), crossings.end());
    std::uint8_t* row = mask->Row(j);
    for (std::size_t k = 0; k + 1 < crossings.size(); k += 2) {
      // Pixels i with crossings[k] <= i + 0.5 < crossings[k + 1].
      const double a = std::clamp(std::ceil(crossings[k] - 0.5), 0.0, static_cast<double>(w));
      const double b = std::clamp(std::ceil(crossings[k + 1] - 0.5), 0.0, static_cast<double>(w));
      for (int i = static_cast<int>(a); i < static_cast<int>(b); ++i) row[i] = value;
    }
  }
}

}  // namespace

void FillOutline(const std::vector<Polygon>& outline, const MaskGrid& grid, std::uint8_t value,
                 ImageU8* mask) {
  SKYSWEEP_CHECK(mask != nullptr && mask->channels() == 1);
  SKYSWEEP_CHECK(grid.sx > 0 && grid.sy > 0);
  if (mask->empty()) return;
  for (const Polygon& polygon : outline) FillPolygon(polygon, grid, value, mask);
}

namespace {
// The image pixels the outline's vertices span (clipped; empty for no outline).
PixelRect OutlineBounds(const std::vector<Polygon>& outline, int width, int height) {
  Roi bounds;
  bool first = true;
  for (const Polygon& polygon : outline) {
    for (const auto& v : polygon) {
      bounds.x0 = first ? v[0] : std::min(bounds.x0, v[0]);
      bounds.y0 = first ? v[1] : std::min(bounds.y0, v[1]);
      bounds.x1 = first ? v[0] : std::max(bounds.x1, v[0]);
      bounds.y1 = first ? v[1] : std::max(bounds.y1, v[1]);
      first = false;
    }
  }
  return first ? PixelRect{} : bounds.CoveredPixels(width, height);
}
}  // namespace

ImageU16 RasterizeOutlines(const std::vector<Roi>& rois, int width, int height) {
  SKYSWEEP_REQUIRE(rois.size() <= std::numeric_limits<std::uint16_t>::max())
      << "mask image: " << rois.size() << " RoIs, at most 65535 fit a 16-bit label image";
  ImageU16 labels(width, height, 1);
  labels.Fill(0);
  for (std::size_t k = 0; k < rois.size(); ++k) {
    // The outline may reach beyond its box (a ground-truth polygon); all of it counts.
    const PixelRect p = OutlineBounds(rois[k].outline, width, height);
    if (p.empty()) continue;
    ImageU8 one(p.width(), p.height(), 1);
    one.Fill(0);
    FillOutline(rois[k].outline, MaskGrid{static_cast<double>(p.x0), static_cast<double>(p.y0)}, 1,
                &one);
    for (int y = 0; y < one.height(); ++y) {
      const std::uint8_t* src = one.Row(y);
      std::uint16_t* dst = labels.Row(p.y0 + y) + p.x0;
      for (int x = 0; x < one.width(); ++x)
        if (src[x] && dst[x] == 0) dst[x] = static_cast<std::uint16_t>(k + 1);
    }
  }
  return labels;
}

ImageU8 OutlineKeepMask(const std::vector<Roi>& rois, int width, int height) {
  // 0 = outside every box, 1 = only in boxes with an outline, 2 = kept.
  ImageU8 state(width, height, 1);
  state.Fill(0);
  for (const Roi& roi : rois) {
    const PixelRect p = roi.CoveredPixels(width, height);
    const std::uint8_t v = roi.outline.empty() ? 2 : 1;
    for (int y = p.y0; y < p.y1; ++y) {
      std::uint8_t* row = state.Row(y);
      for (int x = p.x0; x < p.x1; ++x) row[x] = std::max(row[x], v);
    }
  }
  for (const Roi& roi : rois) FillOutline(roi.outline, MaskGrid{}, 2, &state);
  ImageU8 keep(width, height, 1);
  for (int y = 0; y < height; ++y) {
    const std::uint8_t* s = state.Row(y);
    std::uint8_t* k = keep.Row(y);
    for (int x = 0; x < width; ++x) k[x] = s[x] != 1;
  }
  return keep;
}

std::vector<Polygon> TraceOutline(ImageView<const std::uint8_t> mask, const MaskGrid& grid,
                                  double tolerance, int min_pixels) {
  SKYSWEEP_CHECK(mask.channels == 1);
  std::vector<Polygon> out;
  if (mask.empty()) return out;
  cv::Mat binary = AsMat(mask) != 0;
  cv::Mat up;
  cv::resize(binary, up, cv::Size(2 * mask.width, 2 * mask.height), 0, 0, cv::INTER_NEAREST);
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(up, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
  for (std::vector<cv::Point>& c : contours) {
    // Area of the component in mask pixels (the traced polygon lies a quarter pixel inside).
    const cv::Rect r = cv::boundingRect(c);
    cv::Mat component = cv::Mat::zeros(r.size(), CV_8UC1);
    cv::drawContours(component, std::vector<std::vector<cv::Point>>{c}, 0, cv::Scalar(1),
                     cv::FILLED, cv::LINE_8, cv::noArray(), 0, -r.tl());
    if (cv::countNonZero(component) < 4 * min_pixels) continue;
    if (tolerance > 0) {
      std::vector<cv::Point> simplified;
      cv::approxPolyDP(c, simplified, 2 * tolerance, true);
      if (simplified.size() >= 3) c = std::move(simplified);
    }
    if (c.size() < 3) continue;
    Polygon p;
    p.reserve(c.size());
    for (const cv::Point& v : c) {
      p.push_back({grid.x0 + (v.x + 0.5) / 2 * grid.sx, grid.y0 + (v.y + 0.5) / 2 * grid.sy});
    }
    out.push_back(std::move(p));
  }
  return out;
}

}  // namespace skysweep
