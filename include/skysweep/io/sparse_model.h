// COLMAP sparse models (cameras, images, points3D), text and binary.
//
// Camera models: PINHOLE and SIMPLE_PINHOLE are read directly. Models with distortion
// (SIMPLE_RADIAL, RADIAL, OPENCV, ...) are REJECTED with a message naming the file, line and model:
// undistort the images first (colmap image_undistorter) - the plane sweep assumes pinhole images.
// Poses follow COLMAP: qvec (w, x, y, z) and tvec map world to camera, X_cam = R(q) X + t; the
// skysweep Camera is built as R = R(q)^T (camera-to-world), C = -R(q)^T t.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <map>
#include <string>
#include <vector>

#include "skysweep/core/camera.h"

namespace skysweep {

struct ColmapCamera {
  int id = 0;
  std::string model;  // "PINHOLE" or "SIMPLE_PINHOLE"
  int width = 0, height = 0;
  std::vector<double> params;  // PINHOLE: fx fy cx cy; SIMPLE_PINHOLE: f cx cy
};

struct ColmapPoint2D {
  Eigen::Vector2d xy = Eigen::Vector2d::Zero();
  std::int64_t point3d_id = -1;  // -1: no 3D point
};

struct ColmapImage {
  int id = 0;
  std::string name;
  int camera_id = 0;
  Eigen::Vector4d qvec{1, 0, 0, 0};  // w, x, y, z (world -> camera)
  Eigen::Vector3d tvec = Eigen::Vector3d::Zero();
  std::vector<ColmapPoint2D> points2d;
};

struct ColmapPoint3D {
  std::int64_t id = 0;
  Eigen::Vector3d xyz = Eigen::Vector3d::Zero();
  std::uint8_t rgb[3] = {0, 0, 0};
  double error = 0;
  std::vector<std::pair<int, int>> track;  // (image_id, point2d index)
};

struct SparseModel {
  std::map<int, ColmapCamera> cameras;
  std::map<int, ColmapImage> images;
  std::map<std::int64_t, ColmapPoint3D> points3d;

  // skysweep Camera of an image (validated). Throws InputError for unknown ids.
  Camera CameraOf(int image_id) const;
  // nullptr when absent.
  const ColmapImage* FindImage(const std::string& name) const;
  // Image ids sorted by name: the default sequence (acquisition) order.
  std::vector<int> ImageIdsInNameOrder() const;
  std::vector<std::string> ImageNamesInOrder() const;
  // |C_i - C_(i-1)| of consecutive images in name order (metres); one fewer than the images.
  std::vector<double> ConsecutiveBaselines() const;
  // World positions of the 3D points observed by `image_id` (via its points2d and the tracks).
  std::vector<Eigen::Vector3d> PointsSeenBy(int image_id) const;

  // Adds an image with a PINHOLE camera of its own (id = next free); returns the image id.
  int AddImage(const std::string& name, const Camera& camera);
};

// Reads DIR/{cameras,images,points3D}.txt or, when absent, DIR/*.bin. A missing points3D file is
// accepted (empty point set). Errors name the file and line (text) or byte offset (binary).
SparseModel ReadSparseModel(const std::string& dir);
SparseModel ReadSparseModelText(const std::string& dir);
SparseModel ReadSparseModelBinary(const std::string& dir);

// Writes the three text files (atomically: temporary names, then rename). Creates DIR.
void WriteSparseModelText(const SparseModel& model, const std::string& dir);
// Binary writer (for round-trip tests and interoperability).
void WriteSparseModelBinary(const SparseModel& model, const std::string& dir);

// Quaternion (w, x, y, z) <-> rotation matrix (world -> camera).
Eigen::Matrix3d QuaternionToRotation(const Eigen::Vector4d& qvec);
Eigen::Vector4d RotationToQuaternion(const Eigen::Matrix3d& R);

}  // namespace skysweep
