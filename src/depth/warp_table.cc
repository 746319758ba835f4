// Homography table of the plane sweep (warp_table.h).
#include "warp_table.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace skysweep::depth {

void BuildWarpTable(const Camera& ref, const std::array<Camera, 4>& views,
                    const std::vector<SweepPlane>& planes, WarpTable* table) {
  const int num_planes = static_cast<int>(planes.size());
  const int padded = (num_planes + 15) / 16 * 16;
  table->num_planes = num_planes;
  for (int v = 0; v < 4; ++v) {
    table->width[v] = views[v].width();
    table->height[v] = views[v].height();
    for (int k = 0; k < 9; ++k) table->h[v][k].resize(padded);
    for (int p = 0; p < padded; ++p) {
      const SweepPlane& plane = planes[std::min(p, num_planes - 1)];
      const Matrix3d H = PlaneInducedHomography(ref, views[v], plane.normal, plane.distance);
      for (int k = 0; k < 9; ++k) table->h[v][k][p] = static_cast<float>(H(k / 3, k % 3));
    }
  }
}

PixelRect SampleFootprint(const WarpTable& table, int view, const PixelRect& rect) {
  return SampleFootprint(table, view, rect, 0, table.num_planes);
}

PixelRect SampleFootprint(const WarpTable& table, int view, const PixelRect& rect, int first_plane,
                          int end_plane) {
  const int w = table.width[view], h = table.height[view];
  const PixelRect whole{0, 0, w, h};
  if (rect.empty()) return {};
  const auto& H = table.h[view];
  const double xs[2] = {rect.x0 + 0.5, rect.x1 - 0.5}, ys[2] = {rect.y0 + 0.5, rect.y1 - 0.5};
  double u0 = std::numeric_limits<double>::infinity(), v0 = u0, u1 = -u0, v1 = -u0;
  first_plane = std::max(first_plane, 0);
  end_plane = std::min(end_plane, table.num_planes);
  if (first_plane >= end_plane) return {};
  for (int p = first_plane; p < end_plane; ++p) {
    for (const double y : ys) {
      for (const double x : xs) {
        const double nw = H[6][p] * x + H[7][p] * y + H[8][p];
        if (!(nw > 1e-9)) return whole;
        const double u = (H[0][p] * x + H[1][p] * y + H[2][p]) / nw;
        const double v = (H[3][p] * x + H[4][p] * y + H[5][p]) / nw;
        u0 = std::min(u0, u);
        u1 = std::max(u1, u);
        v0 = std::min(v0, v);
        v1 = std::max(v1, v);
      }
    }
  }
  // Samples take pixel (int(u), int(v)); one pixel of slack on each side for float rounding.
  const auto clampd = [](double a, int hi) {
    return static_cast<int>(std::clamp(a, 0.0, static_cast<double>(hi)));
  };
  PixelRect r{clampd(std::floor(u0) - 1, w), clampd(std::floor(v0) - 1, h),
              clampd(std::floor(u1) + 2, w), clampd(std::floor(v1) + 2, h)};
  if (r.empty()) return {};
  return r;
}

std::vector<std::uint8_t> RefinablePlanes(const std::vector<SweepPlane>& planes) {
  const int num_planes = static_cast<int>(planes.size());
  std::vector<std::uint8_t> refinable(num_planes, 0);
  for (int d = 1; d + 1 < num_planes; ++d) {
    refinable[d] = planes[d - 1].set == planes[d].set && planes[d + 1].set == planes[d].set;
  }
  return refinable;
}

}  // namespace skysweep::depth
