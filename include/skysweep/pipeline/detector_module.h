// The LibTorch half of skysweep - the detector, its training, evaluation and weight import - is a
// separate shared module, libskysweep_torch.so, loaded on the first call of a function below. A
// process that needs no detector (`depth`, `run --full`, `synth`, ...) does not load LibTorch and
// its ~280 libraries: about 110 MB less resident memory and about a second less at start.
//
// Each function throws InputError naming what it was called for when the build has no LibTorch or
// the module cannot be loaded (with the loader's message).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "skysweep/core/image.h"
#include "skysweep/core/roi.h"
#include "skysweep/detect/detector.h"  // DetectOptions, DetectorConfig: declarations free of LibTorch
#include "skysweep/detect/training.h"  // TrainOptions, EvalDetectOptions and their results

namespace skysweep::pipeline {

// A detector loaded by the module, behind an interface without LibTorch types.
class ModuleDetector {
 public:
  virtual ~ModuleDetector() = default;
  // detect::Detector::Detect.
  virtual std::vector<Roi> Detect(ImageView<const std::uint8_t> image,
                                  const detect::DetectOptions& options) const = 0;
  // detect::Detector::Outlines.
  virtual std::vector<Roi> Outlines(ImageView<const std::uint8_t> image,
                                    const std::vector<Roi>& boxes,
                                    const detect::DetectOptions& options) const = 0;
  virtual bool has_masks() const = 0;
  virtual const detect::DetectorConfig& config() const = 0;
};

// detect::Detector::Load (InputError naming the file).
std::unique_ptr<ModuleDetector> LoadModuleDetector(const std::string& model_path);

// detect::RunTrain: trains the Faster R-CNN building detector.
detect::TrainResult TrainDetector(const detect::TrainOptions& options);

// detect::RunEvalDetect: AP50, COCO AP and the PR curve of a model on a data set.
detect::DetectionEvalResult EvaluateDetector(const detect::EvalDetectOptions& options);

// detect::ImportTfjsBackbone: the pretrained TF.js MobileNetV3 as a backbone file; returns the
// number of tensors written.
int ImportTfjsBackbone(const std::string& model_json, const std::string& out_path);

}  // namespace skysweep::pipeline
