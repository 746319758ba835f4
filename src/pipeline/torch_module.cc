#include "torch_module.h"

#include <dlfcn.h>

#include <filesystem>
#include <mutex>
#include <vector>

#include "skysweep/core/error.h"

namespace skysweep::pipeline {
#ifdef SKYSWEEP_WITH_TORCH
namespace {

namespace fs = std::filesystem;
constexpr const char* kModuleFile = "libskysweep_torch.so";

// The folder of the executable or shared library this function is linked into.
fs::path ThisBinaryDir() {
  Dl_info info{};
  if (dladdr(reinterpret_cast<void*>(&ThisBinaryDir), &info) == 0 || info.dli_fname == nullptr) {
    return {};
  }
  std::error_code ec;
  const fs::path binary = fs::canonical(info.dli_fname, ec);
  return ec ? fs::path{} : binary.parent_path();
}

std::vector<fs::path> Candidates() {
  std::vector<fs::path> paths;
  if (const char* env = std::getenv("SKYSWEEP_TORCH_MODULE"); env != nullptr && *env != '\0') {
    paths.emplace_back(env);  // explicit: the only candidate
    return paths;
  }
  // An installed tree: PREFIX/lib/skysweep/ seen from PREFIX/bin/skysweep or from the Python
  // package PREFIX/lib/python3.X/dist-packages/skysweep/ (the closest ancestor first).
  const fs::path dir = ThisBinaryDir();
  if (!dir.empty()) {
    paths.push_back(dir / kModuleFile);
    fs::path ancestor = dir;
    for (int up = 0; up < 4 && ancestor.has_parent_path() && ancestor != ancestor.root_path();
         ++up) {
      ancestor = ancestor.parent_path();
      paths.push_back(ancestor / "lib" / "skysweep" / kModuleFile);
    }
  }
#ifdef SKYSWEEP_TORCH_MODULE_INSTALL_PATH
  paths.emplace_back(SKYSWEEP_TORCH_MODULE_INSTALL_PATH);
#endif
#ifdef SKYSWEEP_TORCH_MODULE_BUILD_PATH
  paths.emplace_back(SKYSWEEP_TORCH_MODULE_BUILD_PATH);
#endif
  return paths;
}

const TorchModule* Load(std::string* error) {
  std::string tried;
  for (const fs::path& path : Candidates()) {
    std::error_code ec;
    if (!fs::exists(path, ec)) {
      tried += (tried.empty() ? "" : ", ") + path.lexically_normal().string();
      continue;
    }
    // RTLD_LOCAL: the module's own copies of the skysweep libraries stay private to it.
    void* handle = dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
    if (handle == nullptr) {
      *error = "cannot load the LibTorch module " + path.string() + ": " + dlerror();
      return nullptr;
    }
    using Entry = const TorchModule* (*)();
    const auto entry = reinterpret_cast<Entry>(dlsym(handle, kTorchModuleSymbol));
    if (entry == nullptr) {
      *error = path.string() + " is not a skysweep LibTorch module (no " +
               std::string(kTorchModuleSymbol) + ")";
      return nullptr;
    }
    return entry();  // never unloaded: its objects and exceptions outlive any call
  }
  *error = "the LibTorch module " + std::string(kModuleFile) + " was not found (looked at " +
           tried + "; set SKYSWEEP_TORCH_MODULE to its path)";
  return nullptr;
}

}  // namespace
#endif

const TorchModule& LoadTorchModule(const std::string& what) {
#ifndef SKYSWEEP_WITH_TORCH
  SKYSWEEP_FAIL() << "this skysweep was built without LibTorch (SKYSWEEP_WITH_TORCH=OFF): " << what
                  << " is unavailable";
#else
  static std::once_flag once;
  static const TorchModule* module = nullptr;
  static std::string error;
  std::call_once(once, [] { module = Load(&error); });
  SKYSWEEP_REQUIRE(module != nullptr) << error << " (needed for " << what << ")";
  return *module;
#endif
}

}  // namespace skysweep::pipeline

namespace skysweep::pipeline {

std::unique_ptr<RoiSource> MakeDetectorRoiSource(const std::string& model_path,
                                                 float score_threshold, double scale,
                                                 int num_threads) {
  SKYSWEEP_REQUIRE_FIELD(!model_path.empty(), "model_path")
      << "is required: no shipped detector model was found (see models/)";
  return LoadTorchModule("the detector; depth of the whole image or RoIs from files need none")
      .make_detector_roi_source(model_path, score_threshold, scale, num_threads);
}

}  // namespace skysweep::pipeline

namespace skysweep::pipeline {

std::unique_ptr<ModuleDetector> LoadModuleDetector(const std::string& model_path) {
  return LoadTorchModule("the detector").load_detector(model_path);
}

detect::TrainResult TrainDetector(const detect::TrainOptions& options) {
  return LoadTorchModule("training the detector").run_train(options);
}

detect::DetectionEvalResult EvaluateDetector(const detect::EvalDetectOptions& options) {
  return LoadTorchModule("evaluating the detector").run_eval_detect(options);
}

int ImportTfjsBackbone(const std::string& model_json, const std::string& out_path) {
  return LoadTorchModule("importing TF.js weights").import_tfjs_backbone(model_json, out_path);
}

}  // namespace skysweep::pipeline
