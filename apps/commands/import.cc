// `skysweep import strecha DIR --out SPARSE_DIR`: a Strecha data set (images + .camera files) as a
// COLMAP text model. All inputs are read and validated before anything is written; a new --out
// folder appears complete or not at all.
// `skysweep import tfjs-backbone MODEL_JSON --out backbone.pt`: the pretrained MobileNetV3 of a
// TF.js graph model as a skysweep backbone file (training's "pretrained").
#include <CLI/CLI.hpp>
#include <algorithm>
#include <iomanip>
#include <iostream>

#include "commands/cli_parse.h"
#include "commands/commands.h"
#include "skysweep/core/error.h"
#include "skysweep/io/sparse_model.h"
#include "skysweep/io/strecha.h"
#include "skysweep/pipeline/detector_module.h"

namespace skysweep::apps {
namespace {

struct ImportOptions {
  std::string input_dir;   // strecha: data set folder
  std::string out_dir;     // strecha: COLMAP text model folder (created)
  std::string model_json;  // tfjs-backbone: the TF.js model.json
  std::string out_file;    // tfjs-backbone: the backbone file written
};

int ImportTfjsBackboneCommand(const ImportOptions& options) {
  const int tensors = pipeline::ImportTfjsBackbone(options.model_json, options.out_file);
  std::cout << "wrote " << options.out_file << " (MobileNetV3-Large x0.75, " << tensors
            << " tensors) from " << options.model_json << "\n";
  return 0;
}

}  // namespace

int RunImportCommand(int argc, char** argv) {
  ImportOptions options;
  CLI::App app("Import a data set as a COLMAP text model.", "skysweep import");
  app.require_subcommand(1);
  CLI::App* strecha = app.add_subcommand(
      "strecha", "Strecha et al. layout: DIR/images/*.jpg + DIR/gt_dense_cameras/NAME.camera");
  strecha->add_option("DIR", options.input_dir, "data set folder")->required();
  strecha->add_option("--out", options.out_dir, "output folder for the COLMAP text model")
      ->required();
  CLI::App* tfjs = app.add_subcommand(
      "tfjs-backbone",
      "MobileNetV3 backbone of a TF.js graph model (model.json + shards) as a backbone file");
  tfjs->add_option("MODEL_JSON", options.model_json,
                   "TF.js model.json (scripts/fetch-pretrained.sh)")
      ->required();
  tfjs->add_option("--out", options.out_file, "backbone file to write (e.g. backbone.pt)")
      ->required();
  if (const int code = ParseCommandLine(app, argc, argv, "import"); code >= 0) return code;
  if (tfjs->parsed()) return ImportTfjsBackboneCommand(options);

  const SparseModel model = ImportStrecha(options.input_dir);
  WriteSparseModelText(model, options.out_dir);

  const std::vector<int> ids = model.ImageIdsInNameOrder();
  const std::vector<double> baselines = model.ConsecutiveBaselines();
  std::cout << "imported " << model.images.size() << " images (" << model.cameras.size()
            << " PINHOLE cameras) from " << options.input_dir << "\n";
  std::cout << "wrote COLMAP text model to " << options.out_dir
            << " (cameras.txt, images.txt, points3D.txt)\n";
  std::cout << "sequence: " << model.images.at(ids.front()).name << " .. "
            << model.images.at(ids.back()).name;
  if (!baselines.empty()) {
    const auto [min_base, max_base] = std::minmax_element(baselines.begin(), baselines.end());
    std::cout << std::fixed << std::setprecision(3) << ", consecutive baselines " << *min_base
              << " - " << *max_base << " m";
  }
  std::cout << "\n";
  return 0;
}

}  // namespace skysweep::apps
