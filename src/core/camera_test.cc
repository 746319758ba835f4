#include "skysweep/core/camera.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>

#include "skysweep/core/error.h"

namespace skysweep {
namespace {

Matrix3d RotationFromAxisAngle(const Vector3d& axis, double angle) {
  return Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
}

// An oblique camera: looking down 45 deg, rotated about the vertical.
Camera ObliqueCamera(const Vector3d& C, double yaw = 0.3) {
  const Matrix3d R =
      RotationFromAxisAngle(Vector3d::UnitZ(), yaw) * RotationFromAxisAngle(Vector3d::UnitX(), 0.8);
  return Camera::FromIntrinsics(800, 820, 321.5, 239.25, 640, 480, R, C);
}

TEST(CameraTest, ProjectionMatrixMatchesConvention) {
  const Camera cam = ObliqueCamera(Vector3d(1, 2, 3));
  const Vector3d X(4, -2, 10);
  const Eigen::Vector4d Xh(X.x(), X.y(), X.z(), 1.0);
  const Vector3d x = cam.P() * Xh;
  // P = K [R^T | -R^T C]
  const Vector3d expected = cam.K() * cam.R().transpose() * (X - cam.C());
  EXPECT_LT((x - expected).norm(), 1e-9);
  const auto px = cam.Project(X);
  if (x.z() > 0) {
    ASSERT_TRUE(px.has_value());
    EXPECT_NEAR(px->x(), x.x() / x.z(), 1e-9);
  } else {
    EXPECT_FALSE(px.has_value());
  }
}

TEST(CameraTest, BackProjectionInvertsProjectionAtZDepth) {
  const Camera cam = ObliqueCamera(Vector3d(-5, 7, 30));
  for (double u : {0.5, 100.25, 639.5}) {
    for (double v : {0.5, 240.0, 479.5}) {
      for (double depth : {1.0, 12.5, 300.0}) {
        const Vector3d X = cam.BackProject(Vector2d(u, v), depth);
        EXPECT_NEAR(cam.WorldToCamera(X).z(), depth, 1e-9);  // z-depth, not ray length
        const auto px = cam.Project(X);
        ASSERT_TRUE(px.has_value());
        EXPECT_NEAR(px->x(), u, 1e-8);
        EXPECT_NEAR(px->y(), v, 1e-8);
      }
    }
  }
}

TEST(CameraTest, PrincipalPointProjectsOntoOpticalAxis) {
  const Camera cam = ObliqueCamera(Vector3d(0, 0, 50));
  const Vector3d X = cam.C() + 20.0 * cam.OpticalAxis();
  const auto px = cam.Project(X);
  ASSERT_TRUE(px.has_value());
  EXPECT_NEAR(px->x(), cam.cx(), 1e-9);
  EXPECT_NEAR(px->y(), cam.cy(), 1e-9);
  EXPECT_NEAR(cam.RayDirection(Vector2d(cam.cx(), cam.cy())).dot(cam.OpticalAxis()), 1.0, 1e-12);
}

TEST(CameraTest, PointBehindCameraDoesNotProject) {
  const Camera cam = ObliqueCamera(Vector3d(0, 0, 50));
  EXPECT_FALSE(cam.Project(cam.C() - 5.0 * cam.OpticalAxis()).has_value());
}

// Pixel-centre convention: pixel (i, j) covers [i, i+1) x [j, j+1). Halving an image by 2x2 area
// averaging maps the centre of the 2x2 block {2i, 2i+1} (continuous 2i + 1) to the centre of pixel
// i (continuous i + 0.5): exactly x' = x / 2, so K scales by the factor without offset terms.
TEST(CameraTest, RescaleKeepsPixelCentres) {
  const Camera cam = ObliqueCamera(Vector3d(3, 1, 40));
  const Camera half = cam.Scaled(0.5);
  EXPECT_EQ(half.width(), 320);
  EXPECT_EQ(half.height(), 240);
  EXPECT_DOUBLE_EQ(half.fx(), 400);
  EXPECT_DOUBLE_EQ(half.cx(), 321.5 / 2);
  const Vector3d X = cam.BackProject(Vector2d(2 * 17 + 1.0, 2 * 33 + 1.0), 25.0);  // block centre
  const auto p = half.Project(X);
  ASSERT_TRUE(p.has_value());
  EXPECT_NEAR(p->x(), 17.5, 1e-9);  // centre of pixel 17 in the half image
  EXPECT_NEAR(p->y(), 33.5, 1e-9);
  const Camera resized = cam.Resized(960, 240);
  EXPECT_DOUBLE_EQ(resized.fx(), 800 * 1.5);
  EXPECT_DOUBLE_EQ(resized.fy(), 820 * 0.5);
  EXPECT_THROW(cam.Scaled(0.0), InputError);
  EXPECT_THROW(cam.Scaled(std::nan("")), InputError);
}

TEST(CameraTest, RelativePoseMapsReferenceFrameToOther) {
  const Camera ref = ObliqueCamera(Vector3d(0, 0, 50), 0.1);
  const Camera other = ObliqueCamera(Vector3d(4, 1, 49), 0.25);
  const RelativePose pose = RelativePoseBetween(ref, other);
  const Vector3d X(3, 30, 2);
  const Vector3d in_ref = ref.WorldToCamera(X);
  const Vector3d in_other = other.WorldToCamera(X);
  EXPECT_LT((pose.R * in_ref + pose.t - in_other).norm(), 1e-9);
  EXPECT_NEAR(pose.R.determinant(), 1.0, 1e-12);
}

TEST(CameraTest, PlaneInducedHomographyAgreesWithBackProjection) {
  const Camera ref = ObliqueCamera(Vector3d(0, 0, 50), 0.1);
  const Camera other = ObliqueCamera(Vector3d(6, -2, 48), 0.2);
  // A fronto-parallel plane at depth 35 and a tilted plane.
  const std::vector<std::pair<Vector3d, double>> planes = {
      {Vector3d(0, 0, -1), 35.0}, {Vector3d(0.2, -0.5, -0.8).normalized(), 28.0}};
  for (const auto& [n, d] : planes) {
    const Matrix3d H = PlaneInducedHomography(ref, other, n, d);
    for (double u : {10.5, 320.0, 600.25}) {
      for (double v : {5.5, 200.0, 470.0}) {
        const Vector2d px(u, v);
        const double z = RayPlaneDepth(ref, px, n, d);
        ASSERT_GT(z, 0);
        const Vector3d Xc = ref.BackProjectToCamera(px, z);
        EXPECT_NEAR(n.dot(Xc) + d, 0.0, 1e-9);  // on the plane
        const auto expected = other.Project(ref.BackProject(px, z));
        ASSERT_TRUE(expected.has_value());
        const Vector3d h = H * Vector3d(u, v, 1.0);
        EXPECT_NEAR(h.x() / h.z(), expected->x(), 1e-7);
        EXPECT_NEAR(h.y() / h.z(), expected->y(), 1e-7);
      }
    }
  }
  // Fronto-parallel convention: n = (0, 0, -1), d = depth.
  EXPECT_NEAR(RayPlaneDepth(ref, Vector2d(100, 100), Vector3d(0, 0, -1), 42.0), 42.0, 1e-12);
}

TEST(CameraTest, RayPlaneDepthFromInverseDistanceAgreesWithDistance) {
  const Camera ref = Camera::FromIntrinsics(500, 520, 160, 120, 320, 240);
  const Vector3d n = Vector3d(0.2, -0.3, -1.0).normalized();
  for (double d : {3.0, 17.5, 250.0}) {
    for (const Vector2d& px : {Vector2d(0.5, 0.5), Vector2d(160, 120), Vector2d(319.5, 10.25)}) {
      const double z = RayPlaneDepthFromInverseDistance(ref, px, n, 1.0 / d);
      EXPECT_NEAR(z, RayPlaneDepth(ref, px, n, d), 1e-9 * d);
      EXPECT_NEAR(n.dot(ref.BackProjectToCamera(px, z)) + d, 0.0, 1e-9 * d);
    }
  }
  // A plane seen edge-on or from behind gives a non-positive or non-finite depth.
  EXPECT_FALSE(RayPlaneDepthFromInverseDistance(ref, Vector2d(160, 120), Vector3d(0, 0, 1), 0.1) >
               0);
}

TEST(CameraTest, RejectsInvalidModels) {
  Matrix3d K;
  K << 800, 0, 320, 0, 800, 240, 0, 0, 1;
  const Matrix3d I = Matrix3d::Identity();
  const Vector3d C = Vector3d::Zero();
  EXPECT_NO_THROW(Camera(K, I, C, 640, 480));
  Matrix3d bad = K;
  bad(0, 0) = std::numeric_limits<double>::infinity();
  EXPECT_THROW(Camera(bad, I, C, 640, 480), InputError);
  bad = K;
  bad(1, 1) = 0;  // singular
  EXPECT_THROW(Camera(bad, I, C, 640, 480), InputError);
  bad = K;
  bad(0, 1) = 3;  // skew
  EXPECT_THROW(Camera(bad, I, C, 640, 480), InputError);
  Matrix3d not_rotation = I;
  not_rotation(0, 0) = 2;
  EXPECT_THROW(Camera(K, not_rotation, C, 640, 480), InputError);
  Matrix3d reflection = I;
  reflection(2, 2) = -1;
  try {
    Camera(K, reflection, C, 640, 480);
    FAIL() << "reflection accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("det R"), std::string::npos) << e.what();
  }
  EXPECT_THROW(Camera(K, I, Vector3d(0, std::nan(""), 0), 640, 480), InputError);
  EXPECT_THROW(Camera(K, I, C, 0, 480), InputError);
}

}  // namespace
}  // namespace skysweep
