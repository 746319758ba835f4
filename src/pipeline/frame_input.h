// Reading a frame and its depth range from a COLMAP model and an images folder: the one policy
// that `RunDepth` and `RunPipeline` share.
#pragma once

#include <string>

#include "skysweep/core/camera.h"
#include "skysweep/core/image.h"
#include "skysweep/depth/depth_engine.h"
#include "skysweep/io/sparse_model.h"

namespace skysweep::pipeline {

// The RGB image images_dir/name. Throws InputError when it cannot be read, or when its size
// differs from its camera's (from the model in `sparse_dir`): images must be stored at the size
// they were calibrated at, the message names the image file and the camera.
ImageU8 ReadFrameImage(const std::string& images_dir, const std::string& name, const Camera& camera,
                       const std::string& sparse_dir);

// Validation shared by the jobs' options: a fixed depth range (both 0 = derived per image), and
// the depth-engine options apart from their range (which the jobs set per image). Empty when
// valid, else one line naming the field.
std::string ValidateFixedDepthRange(double min_depth, double max_depth);
std::string ValidateDepthOptionsWithoutRange(const depth::DepthOptions& options);

// The depth range of the model's 3D points seen by image `image_id` (DepthRangeFromPoints with its
// default percentiles and margin). Throws InputError naming the model and the image when too few
// points qualify.
depth::DepthRange DepthRangeOfImage(const SparseModel& model, const std::string& sparse_dir,
                                    int image_id, const std::string& image_name,
                                    const Camera& camera);

}  // namespace skysweep::pipeline
