// Pinhole camera with the paper's convention, and the geometry built on it.
//
// Conventions (stated once, here, for all of skysweep):
//  * P = K [R^T | -R^T C]: R is the CAMERA-TO-WORLD rotation (its columns are the camera axes in
//    world coordinates), C the camera centre in world coordinates. A world point X maps to the
//    camera frame as X_cam = R^T (X - C). Camera axes: x right, y down, z forward (viewing).
//  * Pixel coordinates are continuous: pixel (i, j) (column i, row j) covers [i, i+1) x [j, j+1),
//    its centre is at (i + 0.5, j + 0.5). This is COLMAP's convention; with it, resizing an image
//    by a factor s (cv::resize, area or bilinear) scales fx, fy, cx, cy by s exactly.
//  * Depth is z-depth: the coordinate along the camera's optical axis, in world units (metres),
//    not the distance along the ray. Invalid depth is 0.
//  * Planes are given in the REFERENCE camera frame as {X : n^T X + d = 0} with unit normal n
//    pointing towards the camera (n_z < 0 for a fronto-parallel plane) and d > 0 its distance.
//    A fronto-parallel plane at depth z is n = (0, 0, -1), d = z.
#pragma once

#include <Eigen/Core>
#include <optional>

namespace skysweep {

using Matrix3d = Eigen::Matrix3d;
using Matrix34d = Eigen::Matrix<double, 3, 4>;
using Vector2d = Eigen::Vector2d;
using Vector3d = Eigen::Vector3d;

class Camera {
 public:
  Camera() = default;
  // Validates: finite values, fx, fy > 0, zero skew, K(2,:) = (0, 0, 1), R a proper rotation
  // (R^T R = I and det R = +1 within 1e-6), width, height > 0. Throws InputError naming the field.
  Camera(const Matrix3d& K, const Matrix3d& R, const Vector3d& C, int width, int height);
  static Camera FromIntrinsics(double fx, double fy, double cx, double cy, int width, int height,
                               const Matrix3d& R = Matrix3d::Identity(),
                               const Vector3d& C = Vector3d::Zero());

  const Matrix3d& K() const { return K_; }
  Matrix3d KInverse() const;
  const Matrix3d& R() const { return R_; }  // camera -> world
  const Vector3d& C() const { return C_; }  // centre in world
  double fx() const { return K_(0, 0); }
  double fy() const { return K_(1, 1); }
  double cx() const { return K_(0, 2); }
  double cy() const { return K_(1, 2); }
  int width() const { return width_; }
  int height() const { return height_; }

  Matrix3d RotationWorldToCamera() const { return R_.transpose(); }
  Matrix34d P() const;                                // K [R^T | -R^T C]
  Vector3d OpticalAxis() const { return R_.col(2); }  // viewing direction in world

  Vector3d WorldToCamera(const Vector3d& X) const { return R_.transpose() * (X - C_); }
  Vector3d CameraToWorld(const Vector3d& X_cam) const { return R_ * X_cam + C_; }
  // Continuous pixel coordinates of a world point; nullopt when it is not in front (z <= 0).
  std::optional<Vector2d> Project(const Vector3d& X) const;
  // The world point at z-depth `depth` on the ray through continuous pixel `pixel`.
  Vector3d BackProject(const Vector2d& pixel, double depth) const;
  // Same, in the camera frame. Inline: the depth conversion calls it once per pixel.
  Vector3d BackProjectToCamera(const Vector2d& pixel, double depth) const {
    return Vector3d((pixel.x() - cx()) / fx() * depth, (pixel.y() - cy()) / fy() * depth, depth);
  }
  // Unit ray direction through `pixel`, world frame.
  Vector3d RayDirection(const Vector2d& pixel) const;
  bool InImage(const Vector2d& pixel) const {
    return pixel.x() >= 0 && pixel.y() >= 0 && pixel.x() < width_ && pixel.y() < height_;
  }

  // The camera of the same view with its image resized by `factor` (> 0): K scaled by factor
  // (exact under the pixel-centre convention), width/height = round(size * factor).
  Camera Scaled(double factor) const;
  // The camera of the image resized to exactly width x height (independent x and y factors).
  Camera Resized(int width, int height) const;

 private:
  Matrix3d K_ = Matrix3d::Identity();
  Matrix3d R_ = Matrix3d::Identity();
  Vector3d C_ = Vector3d::Zero();
  int width_ = 0;
  int height_ = 0;
};

// Rigid motion from the reference camera frame to another camera's frame:
// X_other = R X_ref + t.
struct RelativePose {
  Matrix3d R = Matrix3d::Identity();
  Vector3d t = Vector3d::Zero();
};
RelativePose RelativePoseBetween(const Camera& ref, const Camera& other);

// The homography that maps continuous pixel coordinates of `ref` to those of `other` for points
// on the plane {X : n^T X + d = 0} of the reference frame: H = K_o (R - t n^T / d) K_r^-1.
Matrix3d PlaneInducedHomography(const Camera& ref, const Camera& other, const Vector3d& normal,
                                double distance);

// z-depth (in the reference frame) at which the ray of continuous pixel `pixel` meets the plane
// {n^T X + d = 0}; non-positive or non-finite when the ray misses it in front of the camera.
double RayPlaneDepth(const Camera& ref, const Vector2d& pixel, const Vector3d& normal,
                     double distance);
// Same for the plane given by its inverse distance 1 / d (the plane sweep samples and
// interpolates planes in inverse distance): -1 / (inverse_distance * n^T K^-1 (u, v, 1)).
inline double RayPlaneDepthFromInverseDistance(const Camera& ref, const Vector2d& pixel,
                                               const Vector3d& normal, double inverse_distance) {
  return -1.0 / (inverse_distance * normal.dot(ref.BackProjectToCamera(pixel, 1.0)));
}

}  // namespace skysweep
