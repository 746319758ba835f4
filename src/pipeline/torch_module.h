// The LibTorch half of skysweep - the detector, its training, evaluation and weight import - is a
// separate shared module, libskysweep_torch.so, loaded on first use. A process that needs no
// detector (`depth`, `run --full`, `synth`, ...) does not load LibTorch and its ~280 libraries:
// about 110 MB less resident memory and about a second less at start.
#pragma once

#include <memory>
#include <string>

#include "roi_source.h"
#include "skysweep/detect/detector.h"  // DetectOptions, DetectorConfig: declarations free of LibTorch

namespace skysweep::pipeline {

// A detector loaded by the module, behind an interface without LibTorch types (the Python
// package's Detector).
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

// The module's entry points (one table; the module and the program are built together).
struct TorchModule {
  // train | eval-detect: the CLI subcommand (argv[0] = its name).
  int (*run_command)(const char* name, int argc, char** argv) = nullptr;
  // The detector as a RoI source (InputError when the model cannot be loaded).
  std::unique_ptr<RoiSource> (*make_detector_roi_source)(const std::string& model_path,
                                                         float score_threshold, double scale,
                                                         int num_threads) = nullptr;
  // detect::Detector::Load (InputError naming the file).
  std::unique_ptr<ModuleDetector> (*load_detector)(const std::string& model_path) = nullptr;
  // detect::ImportTfjsBackbone: returns the number of tensors written.
  int (*import_tfjs_backbone)(const std::string& model_json, const std::string& out_path) = nullptr;
};

// Loads the module once per process and returns its table. Looked for at $SKYSWEEP_TORCH_MODULE
// (then only there), else next to the program or library that calls this, in lib/skysweep/ of its
// installed tree (PREFIX/bin or PREFIX/lib/python3.X/dist-packages/skysweep), in the configured
// install prefix and in the build tree. InputError naming `what` when the build
// has no LibTorch, or naming the module and the loader's message when it cannot be loaded.
const TorchModule& LoadTorchModule(const std::string& what);

// The name of the symbol the module exports: `const TorchModule* skysweep_torch_module()`.
inline constexpr const char* kTorchModuleSymbol = "skysweep_torch_module";

}  // namespace skysweep::pipeline
