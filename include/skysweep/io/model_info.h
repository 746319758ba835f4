// Summary and consistency check of a sparse model and its image folder (`skysweep info`).
//
// Inconsistencies (missing image file, unreadable image, image size disagreeing with its camera,
// invalid camera, duplicate image name) are collected as one-line messages, not thrown: the caller
// decides whether they are fatal (`skysweep info --strict`). A model that cannot be read throws.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "skysweep/core/error.h"
#include "skysweep/io/sparse_model.h"

namespace skysweep {

struct ModelInfoOptions {
  // COLMAP model folder (cameras/images/points3D as .txt or .bin). Required.
  std::string sparse_dir;
  // Folder holding the image files named in the model; empty = do not look at image files.
  std::string images_dir;
  // Empty when the options are usable, else the field at fault.
  FieldError Validate() const;
};

struct ModelImageInfo {
  int id = 0;
  std::string name;
  int camera_id = 0;
  int camera_width = 0, camera_height = 0;           // size the camera was calibrated for
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();  // camera centre C, world (metres)
  double baseline_to_previous = 0;  // |C - C_prev| in sequence order; 0 for the first
  int num_points2d = 0;             // keypoints listed in the model
  bool file_checked = false;        // images_dir was given
  bool file_found = false;
  int file_width = 0, file_height = 0;  // size of the image file (0 when not read)
};

struct ModelInfo {
  std::string sparse_dir;
  std::string format;                  // "text" or "binary"
  std::vector<ColmapCamera> cameras;   // by id
  std::vector<ModelImageInfo> images;  // sequence order (image names sorted)
  std::size_t num_points3d = 0;
  std::vector<std::string> inconsistencies;  // one line each, empty when consistent
};

// Reads the model (throws InputError when it cannot be read) and checks it against the images.
ModelInfo InspectSparseModel(const ModelInfoOptions& options);

// Multi-line human-readable report (cameras, image count, sequence order, sizes, warnings).
std::string FormatModelInfo(const ModelInfo& info);

}  // namespace skysweep
