// `skysweep detect --model M --image IMG [--scale S] [--score-threshold T] [--tile WxH]
//  [--nms linear|gaussian|hard] --out rois.json [--overlay out.png] [--mask-out mask.png]
//  [--boxes given.json]`: building RoIs of one image (io/roi_json.h, input-image pixels), with
// their outlines and a mask image when the model has a mask head; with --boxes, the outlines of
// given boxes.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <filesystem>
#include <iostream>

#include "commands/cli_parse.h"
#include "commands/commands.h"
#include "skysweep/core/error.h"
#include "skysweep/detect/detector.h"
#include "skysweep/io/image_io.h"
#include "skysweep/io/roi_json.h"
#include "skysweep/io/roi_mask.h"

namespace skysweep::apps {

int RunDetectCommand(int argc, char** argv) {
  std::string model, image_path, out, overlay, tile, nms = "linear";
  double scale = 0.0, nt = 0.3;
  float threshold = 0.5f;
  int threads = 2, proposals = 0;
  CLI::App app("Detect buildings in one image with a trained Faster R-CNN model.",
               "skysweep detect");
  app.add_option("--model", model, "model file (models/*.skym)")->required();
  app.add_option("--image", image_path, "input image")->required();
  app.add_option("--out", out, "output RoI JSON")->required();
  app.add_option("--overlay", overlay, "also write the image with the boxes drawn");
  std::string mask_out;
  bool no_masks = false;
  app.add_option("--mask-out", mask_out,
                 "models with masks: the building mask image (16-bit PNG, k = the k-th box of "
                 "--out, 0 = background); default: --out with .json replaced by _mask.png");
  app.add_flag("--no-masks", no_masks, "do not compute building outlines");
  std::string boxes_path;
  app.add_option("--boxes", boxes_path,
                 "models with masks: outline these boxes (RoI JSON of the image) instead of "
                 "detecting");
  app.add_option(
      "--scale", scale,
      "resize factor before the network (boxes mapped back); 0 = the model's input size");
  app.add_option("--score-threshold", threshold, "minimum score after Soft-NMS");
  app.add_option("--tile", tile, "tile size WxH (after scaling), e.g. 960x540");
  app.add_option("--nms", nms, "linear | gaussian | hard");
  app.add_option("--nms-iou", nt, "Nt of linear / hard NMS");
  app.add_option("--threads", threads, "LibTorch threads");
  app.add_option("--proposals", proposals,
                 "RPN proposals per image scored by the head (0 = model default)");
  if (const int code = ParseCommandLine(app, argc, argv, "detect"); code >= 0) return code;
  detect::DetectOptions options;
  options.scale = scale;
  options.score_threshold = threshold;
  options.num_threads = threads;
  options.max_proposals = proposals;
  options.nms.method = detect::NmsMethodFromString(nms);
  options.nms.iou_threshold = nt;
  options.masks = !no_masks;
  if (!tile.empty()) {
    SKYSWEEP_REQUIRE(
        std::sscanf(tile.c_str(), "%dx%d", &options.tile_width, &options.tile_height) == 2)
        << "--tile: expected WxH, got '" << tile << "'";
  }
  const std::string error = options.Validate();
  SKYSWEEP_REQUIRE(error.empty()) << error;
  const auto detector = detect::Detector::Load(model);
  const ImageU8 image = ReadImageRgb(image_path);
  RoiList list;
  list.image = std::filesystem::path(image_path).filename().string();
  list.width = image.width();
  list.height = image.height();
  if (boxes_path.empty()) {
    list.rois = detector->Detect(image.view(), options);
  } else {
    const RoiList given = ReadRoiJson(boxes_path);
    SKYSWEEP_REQUIRE(given.width == image.width() && given.height == image.height())
        << boxes_path << ": boxes are for a " << given.width << "x" << given.height << " image, "
        << image_path << " is " << image.width() << "x" << image.height();
    SKYSWEEP_REQUIRE(!no_masks) << "--boxes and --no-masks exclude each other";
    list.rois = detector->Outlines(image.view(), given.rois, options);
  }
  const bool masks = detector->has_masks() && options.masks;
  if (masks && mask_out.empty()) {
    const std::filesystem::path p(out);
    mask_out = (p.parent_path() / (p.stem().string() + "_mask.png")).string();
  }
  WriteRoiJson(out, list);
  if (masks) {
    const ImageU16 labels = RasterizeOutlines(list.rois, list.width, list.height);
    WriteFileAtomically(mask_out,
                        [&](const std::string& temp) { WriteImage16(temp, labels.view()); });
  }
  if (!overlay.empty()) {
    const ImageU8 drawn = DrawRoiOverlay(image.view(), list.rois);
    WriteFileAtomically(overlay, [&](const std::string& temp) { WriteImage(temp, drawn.view()); });
  }
  std::cout << list.rois.size() << " buildings -> " << out;
  if (masks) std::cout << ", masks -> " << mask_out;
  std::cout << '\n';
  return 0;
}

}  // namespace skysweep::apps
