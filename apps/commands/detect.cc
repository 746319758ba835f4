// `skysweep detect --model M --image IMG [--scale S] [--score-threshold T] [--tile WxH]
//  [--nms linear|gaussian|hard] --out rois.json [--overlay out.png] [--mask-out mask.png]
//  [--boxes given.json]`: building RoIs of one image (io/roi_json.h, input-image pixels), with
// their outlines and a mask image when the model has a mask head; with --boxes, the outlines of
// given boxes. Parses the options into a pipeline::DetectRequest and calls pipeline::RunDetect.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <iostream>

#include "commands/cli_parse.h"
#include "commands/commands.h"
#include "skysweep/core/error.h"
#include "skysweep/pipeline/detect_job.h"

namespace skysweep::apps {

namespace {

// The fields of DetectRequest (and its DetectOptions `detect`) as the flags below.
const FieldFlags& DetectFieldFlags() {
  static const FieldFlags kFlags = {
      {"model_path", "--model"},
      {"image_path", "--image"},
      {"out_path", "--out"},
      {"overlay_path", "--overlay"},
      {"mask_path", "--mask-out"},
      {"boxes_path", "--boxes"},
      {"detect.scale", "--scale"},
      {"detect.score_threshold", "--score-threshold"},
      {"detect.tile_width", "--tile width"},
      {"detect.tile_height", "--tile height"},
      {"detect.nms.iou_threshold", "--nms-iou"},
      {"detect.num_threads", "--threads"},
      {"detect.max_proposals", "--proposals"},
  };
  return kFlags;
}

}  // namespace

int RunDetectCommand(int argc, char** argv) {
  pipeline::DetectRequest r;
  detect::DetectOptions& options = r.detect;
  std::string tile, nms = "linear";
  bool no_masks = false;
  CLI::App app("Detect buildings in one image with a trained Faster R-CNN model.",
               "skysweep detect");
  app.add_option("--model", r.model_path, "model file (models/*.skym)")->required();
  app.add_option("--image", r.image_path, "input image")->required();
  app.add_option("--out", r.out_path, "output RoI JSON")->required();
  app.add_option("--overlay", r.overlay_path, "also write the image with the boxes drawn");
  app.add_option("--mask-out", r.mask_path,
                 "models with masks: the building mask image (16-bit PNG, k = the k-th box of "
                 "--out, 0 = background); default: --out with .json replaced by _mask.png");
  app.add_flag("--no-masks", no_masks, "do not compute building outlines");
  app.add_option("--boxes", r.boxes_path,
                 "models with masks: outline these boxes (RoI JSON of the image) instead of "
                 "detecting");
  app.add_option(
      "--scale", options.scale,
      "resize factor before the network (boxes mapped back); 0 = the model's input size");
  app.add_option("--score-threshold", options.score_threshold, "minimum score after Soft-NMS");
  app.add_option("--tile", tile, "tile size WxH (after scaling), e.g. 960x540");
  app.add_option("--nms", nms, "linear | gaussian | hard");
  app.add_option("--nms-iou", options.nms.iou_threshold, "Nt of linear / hard NMS");
  app.add_option("--threads", options.num_threads, "LibTorch threads");
  app.add_option("--proposals", options.max_proposals,
                 "RPN proposals per image scored by the head (0 = model default)");
  if (const int code = ParseCommandLine(app, argc, argv, "detect"); code >= 0) return code;
  options.nms.method = detect::NmsMethodFromString(nms);
  options.masks = !no_masks;
  if (!tile.empty()) {
    SKYSWEEP_REQUIRE(
        std::sscanf(tile.c_str(), "%dx%d", &options.tile_width, &options.tile_height) == 2)
        << "--tile: expected WxH, got '" << tile << "'";
  }

  const pipeline::DetectRunResult out =
      WithFlagNames(DetectFieldFlags(), [&] { return pipeline::RunDetect(r); });
  std::cout << out.num_buildings << " buildings -> " << out.out_path;
  if (!out.mask_path.empty()) std::cout << ", masks -> " << out.mask_path;
  std::cout << '\n';
  return 0;
}

}  // namespace skysweep::apps
