// Strecha et al. (CVPR 2008) ".camera" files and data sets.
//
// A .camera file has 9 text lines: K (3 rows), radial distortion "k1 k2 k3" (must be 0 0 0),
// R (3 rows, CAMERA-TO-WORLD, as skysweep's Camera), C (camera centre), "W H".
#pragma once

#include <string>

#include "skysweep/core/camera.h"
#include "skysweep/io/sparse_model.h"

namespace skysweep {

Camera ReadStrechaCamera(const std::string& path);

// DIR holds images (DIR/images/*.jpg|png or DIR/*.jpg|png) and cameras (DIR/gt_dense_cameras/
// NAME.camera or DIR/NAME.camera beside each image). One PINHOLE camera per image, no points.
SparseModel ImportStrecha(const std::string& dir);

}  // namespace skysweep
