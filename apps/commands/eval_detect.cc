// `skysweep eval-detect --model M (--coco ANN.json [--images DIR] | --dataset spec.json) --out
// DIR`: AP50 (VOC all-point), COCO AP@[.5:.95], PR curve (pr_curve.png / .csv), metrics.json.
#include <CLI/CLI.hpp>
#include <fstream>
#include <iostream>
#include <sstream>

#include "commands/cli_parse.h"
#include "commands/commands.h"
#include "skysweep/core/error.h"
#include "skysweep/detect/training.h"
#include "skysweep/io/image_io.h"
#include "skysweep/pipeline/detector_module.h"

namespace skysweep::apps {

int RunEvalDetectCommand(int argc, char** argv) {
  std::string model, coco, images, dataset, out, nms = "linear", title = "building detector";
  double scale = 0.0;
  float threshold = 0.01f;
  int threads = 2, proposals = 0, long_side = 0;
  CLI::App app("Evaluate a detector model: AP50, COCO AP, PR curve.", "skysweep eval-detect");
  app.add_option("--model", model, "model file")->required();
  app.add_option("--coco", coco, "COCO annotation JSON");
  app.add_option("--images", images, "image folder of the COCO file (default: its folder)");
  app.add_option("--dataset", dataset,
                 "data set JSON object (type coco|voc|cityscapes|box_csv, see docs/detector.md)");
  app.add_option("--out", out, "output folder")->required();
  app.add_option("--scale", scale,
                 "resize factor before the network; 0 = the model's input size (as detect and run)")
      ->capture_default_str();
  app.add_option("--long-side", long_side,
                 "with --scale 0: resize each image to this long side (px) instead of the model's "
                 "input size");
  app.add_option("--score-threshold", threshold, "lowest score kept (low = full PR curve)");
  app.add_option("--nms", nms, "linear | gaussian | hard");
  app.add_option("--proposals", proposals,
                 "RPN proposals scored per image (0 = the model's rpn_post_nms_test)")
      ->check(CLI::NonNegativeNumber);
  app.add_option("--threads", threads, "LibTorch threads");
  app.add_option("--title", title, "plot title");
  if (const int code = ParseCommandLine(app, argc, argv, "eval-detect"); code >= 0) return code;
  SKYSWEEP_REQUIRE(coco.empty() != dataset.empty()) << "give exactly one of --coco and --dataset";
  detect::EvalDetectOptions options;
  options.model = model;
  options.out_dir = out;
  options.title = title;
  options.detect.scale = scale;
  options.detect.input_long_side = long_side;
  options.detect.score_threshold = threshold;
  options.detect.num_threads = threads;
  options.detect.max_proposals = proposals;
  options.detect.nms.method = detect::NmsMethodFromString(nms);
  if (!coco.empty()) {
    options.samples = detect::ReadCocoDataset(coco, images);
  } else {
    options.samples =
        detect::LoadDataset(detect::DatasetSpecFromJson(ReadFileToString(dataset), dataset));
  }
  const detect::DetectionEvalResult r = pipeline::EvaluateDetector(options);
  std::cout << "AP50 " << r.ap50 << "  COCO AP " << r.coco_ap << "  (" << r.num_ground_truth
            << " boxes, " << options.samples.size() << " images) -> " << out << "/metrics.json\n";
  return 0;
}

}  // namespace skysweep::apps
