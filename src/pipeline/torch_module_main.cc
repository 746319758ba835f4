// Entry point of the LibTorch module libskysweep_torch.so (torch_module.h): training, evaluation,
// the detector RoI source, the detector behind ModuleDetector and the TF.js weight import,
// reached through one exported table.
#include "skysweep/detect/detector.h"
#include "skysweep/detect/training.h"
#include "torch_module.h"

namespace skysweep::pipeline {
std::unique_ptr<RoiSource> MakeTorchDetectorRoiSource(const std::string& model_path,
                                                      float score_threshold, double scale,
                                                      int num_threads);
}  // namespace skysweep::pipeline

namespace {

class LoadedDetector final : public skysweep::pipeline::ModuleDetector {
 public:
  explicit LoadedDetector(const std::string& path)
      : detector_(skysweep::detect::Detector::Load(path)) {}
  std::vector<skysweep::Roi> Detect(skysweep::ImageView<const std::uint8_t> image,
                                    const skysweep::detect::DetectOptions& options) const override {
    return detector_->Detect(image, options);
  }
  std::vector<skysweep::Roi> Outlines(
      skysweep::ImageView<const std::uint8_t> image, const std::vector<skysweep::Roi>& boxes,
      const skysweep::detect::DetectOptions& options) const override {
    return detector_->Outlines(image, boxes, options);
  }
  bool has_masks() const override { return detector_->has_masks(); }
  const skysweep::detect::DetectorConfig& config() const override { return detector_->config(); }

 private:
  std::unique_ptr<skysweep::detect::Detector> detector_;
};

std::unique_ptr<skysweep::pipeline::ModuleDetector> LoadDetector(const std::string& path) {
  return std::make_unique<LoadedDetector>(path);
}

}  // namespace

extern "C" __attribute__((visibility("default"))) const skysweep::pipeline::TorchModule*
skysweep_torch_module() {
  static const skysweep::pipeline::TorchModule module = [] {
    skysweep::pipeline::TorchModule m;
    m.run_train = skysweep::detect::RunTrain;
    m.run_eval_detect = skysweep::detect::RunEvalDetect;
    m.make_detector_roi_source = skysweep::pipeline::MakeTorchDetectorRoiSource;
    m.load_detector = LoadDetector;
    m.import_tfjs_backbone = skysweep::detect::ImportTfjsBackbone;
    return m;
  }();
  return &module;
}
