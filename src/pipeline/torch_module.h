// The table of entry points of the LibTorch module (libskysweep_torch.so, built from
// torch_module_main.cc) and its loader. Callers outside the pipeline use the functions of
// skysweep/pipeline/detector_module.h, which go through this table.
#pragma once

#include <memory>
#include <string>

#include "roi_source.h"
#include "skysweep/pipeline/detector_module.h"

namespace skysweep::pipeline {

// The module's entry points (one table; the module and the program are built together).
struct TorchModule {
  // detect::RunTrain.
  detect::TrainResult (*run_train)(const detect::TrainOptions& options) = nullptr;
  // detect::RunEvalDetect.
  detect::DetectionEvalResult (*run_eval_detect)(const detect::EvalDetectOptions& options) =
      nullptr;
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
