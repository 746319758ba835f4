// Detector::Impl and model-file helpers shared by detector.cc and trainer.cc (private; LibTorch).
#pragma once

#include <torch/torch.h>

#include <string>
#include <vector>

#include "faster_rcnn.h"
#include "skysweep/detect/detector.h"

namespace skysweep::detect {

struct Detector::Impl {
  explicit Impl(const DetectorConfig& config);
  // Candidates before NMS with score >= min_score, in `image` pixels; `features` (may be
  // nullptr) receives the feature maps.
  std::vector<Roi> DetectRaw(ImageView<const std::uint8_t> image, float min_score,
                             int max_proposals = 0, FeatureMaps* features = nullptr) const;

  DetectorConfig config;
  mutable FasterRcnn net;
};

// Opens a model file or training checkpoint after CheckArchiveFile (model_archive.h); one-line
// InputError naming the file when it is missing, too large, not an archive or malformed.
void OpenModelArchive(const std::string& path, torch::serialize::InputArchive* archive);
void SaveNet(FasterRcnnImpl& net, const DetectorConfig& config, const std::string& path,
             bool float16);
// Every parameter and buffer from the archive, each checked for shape, dtype (float16 / float32
// for floating point, one of them throughout) and finite values; those whose name starts with
// `may_be_missing` (non-empty) keep their value when the archive lacks them.
void LoadNetWeights(FasterRcnnImpl& net, torch::serialize::InputArchive& archive,
                    const std::string& path, const std::string& may_be_missing = "");
DetectorConfig ReadConfigFromArchive(torch::serialize::InputArchive& archive,
                                     const std::string& path);

}  // namespace skysweep::detect
