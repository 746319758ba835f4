// Homography table of the plane sweep (warp_table.h).
#include "depth/warp_table.h"

#include <algorithm>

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

std::vector<std::uint8_t> RefinablePlanes(const std::vector<SweepPlane>& planes) {
  const int num_planes = static_cast<int>(planes.size());
  std::vector<std::uint8_t> refinable(num_planes, 0);
  for (int d = 1; d + 1 < num_planes; ++d) {
    refinable[d] = planes[d - 1].set == planes[d].set && planes[d + 1].set == planes[d].set;
  }
  return refinable;
}

}  // namespace skysweep::depth
