#include "skysweep/core/roi.h"

#include <algorithm>
#include <cmath>

#include "skysweep/core/error.h"

namespace skysweep {

bool Roi::IsFinite() const {
  return std::isfinite(x0) && std::isfinite(y0) && std::isfinite(x1) && std::isfinite(y1) &&
         std::isfinite(score);
}

Roi Roi::Clipped(int width, int height) const {
  Roi r = *this;
  r.x0 = std::clamp(x0, 0.0, static_cast<double>(width));
  r.x1 = std::clamp(x1, 0.0, static_cast<double>(width));
  r.y0 = std::clamp(y0, 0.0, static_cast<double>(height));
  r.y1 = std::clamp(y1, 0.0, static_cast<double>(height));
  return r;
}

Roi Roi::Scaled(double factor) const {
  Roi r = *this;
  r.x0 *= factor;
  r.y0 *= factor;
  r.x1 *= factor;
  r.y1 *= factor;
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
  }
}

}  // namespace skysweep
