// Homography table of the sweep (warp_table.h).
#include "warp_table.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>

namespace skysweep::depth {
namespace {

TEST(WarpTableTest, EntriesArePlaneInducedHomographiesPaddedWithTheLastPlane) {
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
  const std::vector<SweepPlane> planes = MakeSweepPlanes(o);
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
  BuildWarpTable(ref, views, MakeSweepPlanes(o), &t);
  EXPECT_EQ(t.num_planes, 2);
  EXPECT_EQ(t.h[3][8].size(), 16u);
}

// Every sample the cost kernels can take for a pixel of the rect, over all planes, lies in the
// footprint (checked densely with the kernels' float arithmetic, stages.h).
TEST(WarpTableTest, SampleFootprintHoldsEverySampleOfTheRect) {
  const Camera ref = Camera::FromIntrinsics(200, 200, 80, 60, 160, 120);
  std::array<Camera, 4> views;
  for (int v = 0; v < 4; ++v) {
    const Matrix3d R = Eigen::AngleAxisd(0.03 * (v - 1.5), Vector3d::UnitY()).toRotationMatrix();
    views[v] =
        Camera::FromIntrinsics(200, 200, 80, 60, 160, 120, R, Vector3d(2 * (v - 1.5), 0.3, 0));
  }
  DepthOptions o;
  o.min_depth = 10;
  o.max_depth = 100;
  o.plane_sets = {PlaneSet{{0, 0, -1}, 24}, PlaneSet{{0, 0.4, -1}, 8}};
  WarpTable t;
  BuildWarpTable(ref, views, MakeSweepPlanes(o), &t);
  const PixelRect rect{50, 30, 90, 70};
  for (int v = 0; v < 4; ++v) {
    const PixelRect f = SampleFootprint(t, v, rect);
    ASSERT_FALSE(f.empty());
    EXPECT_LT(f.area(), PixelRect({0, 0, 160, 120}).area()) << v;  // not the whole view
    int samples = 0;
    for (int p = 0; p < t.num_planes; ++p) {
      for (int y = rect.y0; y < rect.y1; ++y) {
        const float yc = static_cast<float>(y) + 0.5f;
        for (int x = rect.x0; x < rect.x1; ++x) {
          const float xc = static_cast<float>(x) + 0.5f;
          const auto& h = t.h[v];
          const float nu = h[0][p] * xc + (h[1][p] * yc + h[2][p]);
          const float nv = h[3][p] * xc + (h[4][p] * yc + h[5][p]);
          const float nw = h[6][p] * xc + (h[7][p] * yc + h[8][p]);
          const float r = 1.0f / nw, u = nu * r, vv = nv * r;
          if (!(nw > 0) || !(u >= 0) || !(u < 160) || !(vv >= 0) || !(vv < 120)) continue;
          const int iu = static_cast<int>(u), iv = static_cast<int>(vv);
          ++samples;
          ASSERT_TRUE(iu >= f.x0 && iu < f.x1 && iv >= f.y0 && iv < f.y1) << v << " " << p;
        }
      }
    }
    EXPECT_GT(samples, 0);
  }
  // A rect whose samples all leave the view has an empty footprint.
  EXPECT_TRUE(SampleFootprint(t, 0, PixelRect{0, 0, 0, 0}).empty());
}

TEST(WarpTableTest, RefinablePlanesHaveBothNeighboursInTheirSet) {
  std::vector<SweepPlane> planes(7);
  for (int d = 0; d < 7; ++d) planes[d].set = d < 4 ? 0 : 1;
  const std::vector<std::uint8_t> r = RefinablePlanes(planes);
  EXPECT_EQ(r, (std::vector<std::uint8_t>{0, 1, 1, 0, 0, 1, 0}));
  EXPECT_EQ(RefinablePlanes({}).size(), 0u);
}

}  // namespace
}  // namespace skysweep::depth
