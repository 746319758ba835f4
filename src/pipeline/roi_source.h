// Where a key-frame's RoIs come from: the detector, a folder of RoI files, or nothing (--full).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "skysweep/core/image.h"
#include "skysweep/core/roi.h"

namespace skysweep::pipeline {

class RoiSource {
 public:
  virtual ~RoiSource() = default;
  // Boxes in the image's pixel coordinates, highest score first.
  virtual std::vector<Roi> Find(const std::string& image_name, ImageView<const std::uint8_t> image) = 0;
  virtual std::string Describe() const = 0;
};

// The detector (InputError when the build has no LibTorch or the model cannot be loaded).
std::unique_ptr<RoiSource> MakeDetectorRoiSource(const std::string& model_path,
                                                 float score_threshold, double scale,
                                                 int num_threads);
// DIR/<name without extension>.json per image (io/roi_json.h); boxes below the threshold dropped.
std::unique_ptr<RoiSource> MakeFileRoiSource(const std::string& dir, float score_threshold);

}  // namespace skysweep::pipeline
