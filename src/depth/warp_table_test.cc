// Homography table of the sweep (warp_table.h).
#include "depth/warp_table.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

namespace skysweep::depth {
namespace {

TEST(WarpTable, EntriesArePlaneInducedHomographiesPaddedWithTheLastPlane) {
  const Camera ref = Camera::FromIntrinsics(100, 100, 32, 24, 64, 48);
  std::array<Camera, 4> views;
  for (int v = 0; v < 4; ++v) {
    const Matrix3d R = Eigen::AngleAxisd(0.02 * (v - 1.5), Vector3d::UnitY()).toRotationMatrix();
    views[v] = Camera::FromIntrinsics(90 + v, 95, 30, 20, 60 + v, 40, R, Vector3d(v - 1.5, 0, 0));
  }
  DepthOptions o;
  o.min_depth = 5;
  o.max_depth = 50;
  o.plane_sets = {PlaneSet{{0, 0, -1}, 3}, PlaneSet{{0.3, 0, -1}, 2}};
  const std::vector<SweepPlane> planes = MakeSweepPlanes(ref, o);
  WarpTable t;
  BuildWarpTable(ref, views, planes, &t);
  EXPECT_EQ(t.num_planes, 5);
  for (int v = 0; v < 4; ++v) {
    EXPECT_EQ(t.width[v], 60 + v);
    EXPECT_EQ(t.height[v], 40);
    for (int k = 0; k < 9; ++k) ASSERT_EQ(t.h[v][k].size(), 16u);
    for (int p = 0; p < 16; ++p) {
      const SweepPlane& pl = planes[std::min(p, 4)];
      const Matrix3d H = PlaneInducedHomography(ref, views[v], pl.normal, pl.distance);
      for (int k = 0; k < 9; ++k) {
        EXPECT_EQ(t.h[v][k][p], static_cast<float>(H(k / 3, k % 3))) << v << " " << k << " " << p;
      }
    }
  }
  // The table is reused: fewer planes shrink it.
  o.plane_sets = {PlaneSet{{0, 0, -1}, 2}};
  BuildWarpTable(ref, views, MakeSweepPlanes(ref, o), &t);
  EXPECT_EQ(t.num_planes, 2);
  EXPECT_EQ(t.h[3][8].size(), 16u);
}

TEST(WarpTable, RefinablePlanesHaveBothNeighboursInTheirSet) {
  std::vector<SweepPlane> planes(7);
  for (int d = 0; d < 7; ++d) planes[d].set = d < 4 ? 0 : 1;
  const std::vector<std::uint8_t> r = RefinablePlanes(planes);
  EXPECT_EQ(r, (std::vector<std::uint8_t>{0, 1, 1, 0, 0, 1, 0}));
  EXPECT_EQ(RefinablePlanes({}).size(), 0u);
}

}  // namespace
}  // namespace skysweep::depth
