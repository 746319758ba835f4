#include "frame_input.h"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "skysweep/core/error.h"
#include "skysweep/io/image_io.h"

namespace skysweep::pipeline {

ImageU8 ReadFrameImage(const std::string& images_dir, const std::string& name, const Camera& camera,
                       const std::string& sparse_dir) {
  const std::string path = (std::filesystem::path(images_dir) / name).string();
  ImageU8 image = ReadImageRgb(path);
  SKYSWEEP_REQUIRE(image.width() == camera.width() && image.height() == camera.height())
      << path << ": image is " << image.width() << "x" << image.height() << " but its camera in "
      << sparse_dir << " is " << camera.width() << "x" << camera.height();
  return image;
}

int DepthScaledSize(int size, double scale) {
  return std::max(1, static_cast<int>(std::lround(size * scale)));
}

ScaledFrameImage ReadFrameImageForScale(const std::string& images_dir, const std::string& name,
                                        const Camera& camera, const std::string& sparse_dir,
                                        double scale) {
  if (!ReadsFramesReduced(scale)) {
    ScaledFrameImage f;
    f.image = ReadFrameImage(images_dir, name, camera, sparse_dir);
    f.camera = camera;
    f.stored_width = camera.width();
    f.stored_height = camera.height();
    return f;
  }
  const std::string path = (std::filesystem::path(images_dir) / name).string();
  ScaledFrameImage f;
  ReadImageSize(path, &f.stored_width, &f.stored_height);
  SKYSWEEP_REQUIRE(f.stored_width == camera.width() && f.stored_height == camera.height())
      << path << ": image is " << f.stored_width << "x" << f.stored_height << " but its camera in "
      << sparse_dir << " is " << camera.width() << "x" << camera.height();
  const int w = DepthScaledSize(f.stored_width, scale);
  const int h = DepthScaledSize(f.stored_height, scale);
  f.image = ReadImageRgbResized(path, w, h);
  f.camera = camera.Resized(w, h);
  return f;
}

FieldError ValidateFixedDepthRange(double min_depth, double max_depth) {
  if (min_depth == 0 && max_depth == 0) return {};
  if (!(std::isfinite(min_depth) && min_depth > 0)) {
    return InvalidField("min_depth")
           << "= " << min_depth << " must be > 0 (or the range 0, 0: from the sparse points)";
  }
  if (!(std::isfinite(max_depth) && max_depth > min_depth)) {
    return InvalidField("max_depth")
           << "= " << max_depth << " must be finite and greater than the minimum (" << min_depth
           << ")";
  }
  return {};
}

FieldError ValidateDepthOptionsWithoutRange(const depth::DepthOptions& options) {
  depth::DepthOptions o = options;
  o.min_depth = 1.0;  // any valid range: the jobs set it per image
  o.max_depth = 2.0;
  return o.Validate();
}

depth::DepthRange DepthRangeOfImage(const SparseModel& model, const std::string& sparse_dir,
                                    int image_id, const std::string& image_name,
                                    const Camera& camera) {
  try {
    return depth::DepthRangeFromPoints(camera, model.PointsSeenBy(image_id));
  } catch (const InputError& e) {
    throw InputError("min_depth", "must be given (and the maximum): " + sparse_dir + ": image '" +
                                      image_name + "': " + e.what());
  }
}

}  // namespace skysweep::pipeline
