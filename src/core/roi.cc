#include "skysweep/core/roi.h"

#include <algorithm>
#include <cmath>

#include "skysweep/core/error.h"

namespace skysweep {

bool Roi::IsFinite() const {
  if (!(std::isfinite(x0) && std::isfinite(y0) && std::isfinite(x1) && std::isfinite(y1) &&
        std::isfinite(score)))
    return false;
  for (const Polygon& polygon : outline)
    for (const auto& v : polygon)
      if (!std::isfinite(v[0]) || !std::isfinite(v[1])) return false;
  return true;
}

Roi Roi::Clipped(int width, int height) const {
  const double w = width, h = height;
  Roi r = *this;
  r.x0 = std::clamp(x0, 0.0, w);
  r.x1 = std::clamp(x1, 0.0, w);
  r.y0 = std::clamp(y0, 0.0, h);
  r.y1 = std::clamp(y1, 0.0, h);
  for (Polygon& polygon : r.outline) {
    for (auto& v : polygon) {
      v[0] = std::clamp(v[0], 0.0, w);
      v[1] = std::clamp(v[1], 0.0, h);
    }
  }
  return r;
}

Roi Roi::Scaled(double factor) const { return Scaled(factor, factor); }

Roi Roi::Scaled(double sx, double sy) const {
  Roi r = *this;
  r.x0 *= sx;
  r.y0 *= sy;
  r.x1 *= sx;
  r.y1 *= sy;
  for (Polygon& polygon : r.outline) {
    for (auto& v : polygon) {
      v[0] *= sx;
      v[1] *= sy;
    }
  }
  return r;
}

PixelRect Roi::CoveredPixels(int width, int height) const {
  // empty() is true for NaN coordinates; clamping in double before the cast keeps every value
  // (also +-inf and 1e300) inside int range.
  if (empty()) return {};
  const auto to_pixel = [](double v, int limit) {
    return static_cast<int>(std::clamp(v, 0.0, static_cast<double>(std::max(limit, 0))));
  };
  PixelRect p;
  p.x0 = to_pixel(std::floor(x0), width);
  p.y0 = to_pixel(std::floor(y0), height);
  p.x1 = to_pixel(std::ceil(x1), width);
  p.y1 = to_pixel(std::ceil(y1), height);
  return p;
}

Roi Intersection(const Roi& a, const Roi& b) {
  Roi r = a;
  r.x0 = std::max(a.x0, b.x0);
  r.y0 = std::max(a.y0, b.y0);
  r.x1 = std::min(a.x1, b.x1);
  r.y1 = std::min(a.y1, b.y1);
  return r;
}

Roi Union(const Roi& a, const Roi& b) {
  if (a.empty()) return b;
  if (b.empty()) return a;
  Roi r = a;
  r.x0 = std::min(a.x0, b.x0);
  r.y0 = std::min(a.y0, b.y0);
  r.x1 = std::max(a.x1, b.x1);
  r.y1 = std::max(a.y1, b.y1);
  r.score = std::max(a.score, b.score);
  return r;
}

double IoU(const Roi& a, const Roi& b) {
  if (a.empty() || b.empty()) return 0.0;
  const double inter = Intersection(a, b).area();
  const double uni = a.area() + b.area() - inter;
  return uni > 0 ? inter / uni : 0.0;
}

void ValidateRois(const std::vector<Roi>& rois, int width, int height, const std::string& what) {
  constexpr double kTol = 1e-3;
  for (std::size_t i = 0; i < rois.size(); ++i) {
    const Roi& r = rois[i];
    SKYSWEEP_REQUIRE(r.IsFinite())
        << what << ": roi " << i << " has non-finite coordinates or score";
    SKYSWEEP_REQUIRE(!r.empty()) << what << ": roi " << i << " is empty (x0=" << r.x0
                                 << " y0=" << r.y0 << " x1=" << r.x1 << " y1=" << r.y1 << ")";
    SKYSWEEP_REQUIRE(r.x0 >= -kTol && r.y0 >= -kTol && r.x1 <= width + kTol &&
                     r.y1 <= height + kTol)
        << what << ": roi " << i << " (" << r.x0 << "," << r.y0 << ")-(" << r.x1 << "," << r.y1
        << ") lies outside the " << width << "x" << height << " image";
    for (std::size_t k = 0; k < r.outline.size(); ++k) {
      SKYSWEEP_REQUIRE(r.outline[k].size() >= 3)
          << what << ": roi " << i << " outline " << k << " has " << r.outline[k].size()
          << " vertices (a polygon needs >= 3)";
      for (const auto& v : r.outline[k]) {
        SKYSWEEP_REQUIRE(v[0] >= -kTol && v[1] >= -kTol && v[0] <= width + kTol &&
                         v[1] <= height + kTol)
            << what << ": roi " << i << " outline vertex (" << v[0] << "," << v[1]
            << ") lies outside the " << width << "x" << height << " image";
      }
    }
  }
}

}  // namespace skysweep
