#include "skysweep/core/camera.h"

#include <Eigen/LU>
#include <cmath>

#include "skysweep/core/error.h"

namespace skysweep {
namespace {

template <typename M>
bool AllFinite(const M& m) {
  return m.allFinite();
}

}  // namespace

Camera::Camera(const Matrix3d& K, const Matrix3d& R, const Vector3d& C, int width, int height)
    : K_(K), R_(R), C_(C), width_(width), height_(height) {
  SKYSWEEP_REQUIRE(AllFinite(K)) << "camera K has non-finite entries";
  SKYSWEEP_REQUIRE(AllFinite(R)) << "camera R has non-finite entries";
  SKYSWEEP_REQUIRE(AllFinite(C)) << "camera centre C has non-finite entries";
  SKYSWEEP_REQUIRE(width > 0 && height > 0)
      << "camera image size " << width << "x" << height << " is not positive";
  SKYSWEEP_REQUIRE(K(0, 0) > 0 && K(1, 1) > 0) << "camera K is singular or mirrored: fx=" << K(0, 0)
                                               << " fy=" << K(1, 1) << " (expected > 0)";
  SKYSWEEP_REQUIRE(std::abs(K(0, 1)) < 1e-9)
      << "camera K has skew " << K(0, 1) << " (only zero skew is supported)";
  SKYSWEEP_REQUIRE(std::abs(K(1, 0)) < 1e-9 && std::abs(K(2, 0)) < 1e-9 &&
                   std::abs(K(2, 1)) < 1e-9 && std::abs(K(2, 2) - 1.0) < 1e-9)
      << "camera K is not upper triangular with K(2,2) = 1";
  const double orth_err = (R.transpose() * R - Matrix3d::Identity()).cwiseAbs().maxCoeff();
  SKYSWEEP_REQUIRE(orth_err < 1e-5) << "camera R is not a rotation: |R^T R - I| = " << orth_err;
  const double det = R.determinant();
  SKYSWEEP_REQUIRE(std::abs(det - 1.0) < 1e-5)
      << "camera R is not a proper rotation: det R = " << det << " (expected +1)";
}

Camera Camera::FromIntrinsics(double fx, double fy, double cx, double cy, int width, int height,
                              const Matrix3d& R, const Vector3d& C) {
  Matrix3d K;
  K << fx, 0, cx, 0, fy, cy, 0, 0, 1;
  return Camera(K, R, C, width, height);
}

Matrix3d Camera::KInverse() const {
  Matrix3d Ki = Matrix3d::Identity();
  Ki(0, 0) = 1.0 / fx();
  Ki(1, 1) = 1.0 / fy();
  Ki(0, 2) = -cx() / fx();
  Ki(1, 2) = -cy() / fy();
  return Ki;
}

Matrix34d Camera::P() const {
  Matrix34d Rt;
  Rt.leftCols<3>() = R_.transpose();
  Rt.col(3) = -R_.transpose() * C_;
  return K_ * Rt;
}

std::optional<Vector2d> Camera::Project(const Vector3d& X) const {
  const Vector3d x = K_ * WorldToCamera(X);
  if (!(x.z() > 0)) return std::nullopt;
  return Vector2d(x.x() / x.z(), x.y() / x.z());
}

Vector3d Camera::BackProject(const Vector2d& pixel, double depth) const {
  return CameraToWorld(BackProjectToCamera(pixel, depth));
}

Vector3d Camera::RayDirection(const Vector2d& pixel) const {
  return (R_ * BackProjectToCamera(pixel, 1.0)).normalized();
}

Camera Camera::Scaled(double factor) const {
  SKYSWEEP_REQUIRE(factor > 0 && std::isfinite(factor))
      << "scale factor " << factor << " must be positive";
  const int w = std::max(1, static_cast<int>(std::lround(width_ * factor)));
  const int h = std::max(1, static_cast<int>(std::lround(height_ * factor)));
  return Resized(w, h);
}

Camera Camera::Resized(int width, int height) const {
  SKYSWEEP_REQUIRE(width > 0 && height > 0) << "resized size " << width << "x" << height;
  const double sx = static_cast<double>(width) / width_;
  const double sy = static_cast<double>(height) / height_;
  Matrix3d K = K_;
  K(0, 0) *= sx;
  K(0, 2) *= sx;
  K(1, 1) *= sy;
  K(1, 2) *= sy;
  return Camera(K, R_, C_, width, height);
}

RelativePose RelativePoseBetween(const Camera& ref, const Camera& other) {
  // X_ref = R_r^T (X - C_r)  =>  X = R_r X_ref + C_r;  X_o = R_o^T (X - C_o).
  RelativePose pose;
  pose.R = other.R().transpose() * ref.R();
  pose.t = other.R().transpose() * (ref.C() - other.C());
  return pose;
}

Matrix3d PlaneInducedHomography(const Camera& ref, const Camera& other, const Vector3d& normal,
                                double distance) {
  SKYSWEEP_CHECK(distance != 0 && std::isfinite(distance)) << "plane distance " << distance;
  const RelativePose pose = RelativePoseBetween(ref, other);
  // On the plane -n^T X / d = 1, so X_o = R X + t = (R - t n^T / d) X.
  const Matrix3d H = other.K() * (pose.R - pose.t * normal.transpose() / distance) * ref.KInverse();
  return H;
}

double RayPlaneDepth(const Camera& ref, const Vector2d& pixel, const Vector3d& normal,
                     double distance) {
  // Ray X = z * r with r = K^-1 (u, v, 1) (r_z = 1, so z is the z-depth): n^T r z + d = 0.
  const Vector3d r = ref.BackProjectToCamera(pixel, 1.0);
  const double denom = normal.dot(r);
  return -distance / denom;
}

}  // namespace skysweep
