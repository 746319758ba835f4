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

// A frame as the depth engine works on it.
struct ScaledFrameImage {
  ImageU8 image;                            // RGB at `camera`'s size
  Camera camera;                            // the stored camera Resized() to the image
  int stored_width = 0, stored_height = 0;  // size of the file (and of its camera in the model)
};

// The size the depth engine gives an image of `size` pixels at `scale` (rounded to nearest, >= 1).
int DepthScaledSize(int size, double scale);

// The frame images_dir/name read at DepthScaledSize(stored size, scale) when scale <= 1/2 (a JPEG
// decoded at that size, ReadImageRgbResized), else at its stored size; the camera follows the
// image. The stored size must equal the camera's (same errors as ReadFrameImage).
ScaledFrameImage ReadFrameImageForScale(const std::string& images_dir, const std::string& name,
                                        const Camera& camera, const std::string& sparse_dir,
                                        double scale);
// True when ReadFrameImageForScale reads frames below their stored size at this depth scale.
inline bool ReadsFramesReduced(double scale) { return scale <= 0.5; }

// Validation shared by the jobs' options: a fixed depth range (fields min_depth, max_depth; both
// 0 = derived per image), and the depth-engine options apart from their range (which the jobs set
// per image). Empty when valid, else the field at fault.
FieldError ValidateFixedDepthRange(double min_depth, double max_depth);
FieldError ValidateDepthOptionsWithoutRange(const depth::DepthOptions& options);

// The depth range of the model's 3D points seen by image `image_id` (DepthRangeFromPoints with its
// default percentiles and margin). Throws InputError for field min_depth (a fixed range is then
// needed), naming the model and the image, when too few points qualify.
depth::DepthRange DepthRangeOfImage(const SparseModel& model, const std::string& sparse_dir,
                                    int image_id, const std::string& image_name,
                                    const Camera& camera);

}  // namespace skysweep::pipeline
