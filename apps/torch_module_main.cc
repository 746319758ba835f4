// Entry point of the LibTorch module libskysweep_torch.so (pipeline/torch_module.h): the training
// and evaluation subcommands, the detector RoI source, the detector behind ModuleDetector
// (`detect`, Python) and the TF.js weight import, reached by the program through one exported
// table.
#include <string_view>

#include "commands/commands.h"
#include "pipeline/torch_module.h"
#include "skysweep/core/error.h"
#include "skysweep/detect/detector.h"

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

int RunCommand(const char* name, int argc, char** argv) {
  const std::string_view n = name;
  if (n == "train") return skysweep::apps::RunTrainCommand(argc, argv);
  if (n == "eval-detect") return skysweep::apps::RunEvalDetectCommand(argc, argv);
  SKYSWEEP_FAIL() << "the LibTorch module has no command '" << n << "'";
  return 2;
}

}  // namespace

extern "C" __attribute__((visibility("default"))) const skysweep::pipeline::TorchModule*
skysweep_torch_module() {
  static const skysweep::pipeline::TorchModule module = [] {
    skysweep::pipeline::TorchModule m;
    m.run_command = RunCommand;
    m.make_detector_roi_source = skysweep::pipeline::MakeTorchDetectorRoiSource;
    m.load_detector = LoadDetector;
    m.import_tfjs_backbone = skysweep::detect::ImportTfjsBackbone;
    return m;
  }();
  return &module;
}
