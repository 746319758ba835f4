// Building RoIs of one image from files (`skysweep detect`): loads a detector model (through the
// LibTorch module, pipeline/torch_module.h), reads the image, detects its buildings - or, given
// boxes, outlines them with the model's mask head - and writes:
//   out_path      RoI JSON (io/roi_json.h) in the image's pixels, with the outlines of a mask head
//   mask_path     models with a mask head and detect.masks: 16-bit PNG labels, k = the k-th RoI
//                 of out_path (RasterizeOutlines, io/roi_mask.h), 0 = background
//   overlay_path  when set: the image with the boxes and outlines drawn (DrawRoiOverlay)
// Everything is computed before the first file is written. Each file is written atomically, and
// when one cannot be written those written before it are removed: a failed call leaves none of
// its outputs.
#pragma once

#include <string>

#include "skysweep/core/error.h"
#include "skysweep/detect/detector.h"
#include "skysweep/io/roi_json.h"

namespace skysweep::pipeline {

struct DetectRequest {
  std::string model_path;    // detector model file (models/*.skym)
  std::string image_path;    // RGB or gray image
  std::string out_path;      // RoI JSON to write
  std::string overlay_path;  // image with the boxes drawn; empty = none
  // Label image of a mask head; empty = out_path with its extension replaced by "_mask.png".
  std::string mask_path;
  // RoI JSON of the image (its width and height): outline these boxes instead of detecting.
  // Needs a model with a mask head and detect.masks. Empty = detect.
  std::string boxes_path;
  detect::DetectOptions detect;

  FieldError Validate() const;  // empty when valid, else the first field at fault
};

struct DetectRunResult {
  RoiList rois;           // as written to out_path (image = the image's file name)
  int num_buildings = 0;  // rois.rois.size()
  // The files written; mask_path and overlay_path are empty when not written.
  std::string out_path, mask_path, overlay_path;
};

// Throws InputError (naming the file or the field) for invalid requests or inputs, and when the
// LibTorch module or the model cannot be loaded; writes nothing then.
DetectRunResult RunDetect(const DetectRequest& request);

}  // namespace skysweep::pipeline
