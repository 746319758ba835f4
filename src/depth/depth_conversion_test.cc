// Ray-plane depth of the winning planes (depth_conversion.h).
#include "depth_conversion.h"

#include <gtest/gtest.h>

namespace skysweep::depth {
namespace {

struct Maps {
  ImageF32 index, conf, depth;
  Maps(int w, int h) : index(w, h), conf(w, h), depth(w, h) {}
};

std::vector<SweepPlane> FrontoParallel(std::initializer_list<double> distances) {
  std::vector<SweepPlane> planes;
  for (double d : distances) planes.push_back(SweepPlane{Vector3d(0, 0, -1), d, 0});
  return planes;
}

TEST(DepthConversionTest, IntegerAndFractionalIndices) {
  const Camera cam = Camera::FromIntrinsics(50, 50, 4, 3, 8, 6);
  const std::vector<SweepPlane> planes = FrontoParallel({10.0, 20.0, 40.0});
  Maps m(8, 6);
  m.conf.Fill(0.5f);
  m.index(0, 0) = 0.0f;
  m.index(1, 0) = 1.0f;
  m.index(2, 0) = 0.5f;   // inverse distance halfway between 1/10 and 1/20
  m.index(3, 0) = 2.0f;   // the last plane
  m.index(4, 0) = 2.7f;   // beyond the last plane: the last plane
  m.index(5, 0) = -1.0f;  // no winner
  const long long covered =
      PlaneIndexToDepth(cam, planes, 0.0, m.index.view(), m.conf.view(), m.depth.view());
  EXPECT_EQ(covered, 48);
  EXPECT_NEAR(m.depth(0, 0), 10.0, 1e-5);
  EXPECT_NEAR(m.depth(1, 0), 20.0, 1e-5);
  EXPECT_NEAR(m.depth(2, 0), 1.0 / (0.5 * (0.1 + 0.05)), 1e-5);
  EXPECT_NEAR(m.depth(3, 0), 40.0, 1e-5);
  EXPECT_NEAR(m.depth(4, 0), 40.0, 1e-5);
  EXPECT_EQ(m.depth(5, 0), 0.0f);
}

TEST(DepthConversionTest, UncoveredAndUnconfidentPixelsAreInvalid) {
  const Camera cam = Camera::FromIntrinsics(50, 50, 4, 3, 8, 6);
  Maps m(8, 6);
  m.conf.Fill(0.5f);
  m.conf(1, 1) = -1.0f;  // no domain
  m.conf(2, 1) = 0.1f;   // below min_confidence
  const long long covered = PlaneIndexToDepth(cam, FrontoParallel({10.0, 20.0}), 0.2,
                                              m.index.view(), m.conf.view(), m.depth.view());
  EXPECT_EQ(covered, 47);
  EXPECT_EQ(m.conf(1, 1), 0.0f);
  EXPECT_EQ(m.depth(1, 1), 0.0f);
  EXPECT_EQ(m.conf(2, 1), 0.1f);
  EXPECT_EQ(m.depth(2, 1), 0.0f);
  EXPECT_NEAR(m.depth(3, 1), 10.0, 1e-5);
}

TEST(DepthConversionTest, TiltedPlaneMatchesRayPlaneDepthAndMissesAreInvalid) {
  const Camera cam = Camera::FromIntrinsics(40, 40, 10, 8, 20, 16);
  const Vector3d n = Vector3d(0.6, 0, -0.8);  // unit; seen edge-on where x / f = 0.8 / 0.6
  std::vector<SweepPlane> planes = {SweepPlane{n, 8.0, 0}, SweepPlane{n, 9.0, 0}};
  Maps m(20, 16);
  m.conf.Fill(1.0f);
  PlaneIndexToDepth(cam, planes, 0.0, m.index.view(), m.conf.view(), m.depth.view());
  for (int y = 0; y < 16; y += 5) {
    for (int x = 0; x < 20; x += 3) {
      const double z = RayPlaneDepth(cam, Vector2d(x + 0.5, y + 0.5), n, 8.0);
      EXPECT_NEAR(m.depth(x, y), z > 0 ? z : 0.0, 1e-4 * z) << x << " " << y;
    }
  }
  // A plane facing away from the camera gives no depth.
  planes = {SweepPlane{Vector3d(0, 0, 1), 8.0, 0}, SweepPlane{Vector3d(0, 0, 1), 9.0, 0}};
  PlaneIndexToDepth(cam, planes, 0.0, m.index.view(), m.conf.view(), m.depth.view());
  EXPECT_EQ(m.depth(10, 8), 0.0f);
}

}  // namespace
}  // namespace skysweep::depth
