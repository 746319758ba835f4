// Depth of one reference image from files (`skysweep depth`): reads a COLMAP model, the five
// images of the bundle and optional RoIs, runs the selective plane-sweep depth engine
// (depth_engine.h) and writes into out_dir:
//   depth.pfm (z-depth, metres, 0 = invalid), depth.png (colourised), confidence.pfm,
//   depth.ply (coloured points, every ply_stride-th pixel), mask.png (when the RoIs carry
//   outlines) and run.json (inputs, options, timings, counts).
// Everything is computed before the first file is written; each file is written atomically.
// Images must have the size of their camera in the model, and at a depth scale <= 1/2 they are
// read at the depth resolution (JPEG DCT scaling, then an exact area resize): the policy of
// RunPipeline too. RoI files are in stored-image pixels.
#pragma once

#include <array>
#include <string>
#include <vector>

#include "skysweep/core/error.h"
#include "skysweep/depth/depth_engine.h"
#include "skysweep/depth/depth_options.h"

namespace skysweep::pipeline {

struct DepthRequest {
  std::string sparse_dir;  // COLMAP model (text or binary)
  std::string images_dir;  // folder holding the images named in the model
  std::string reference;   // reference image name
  // Matching views ref-2, ref-1, ref+1, ref+2; empty = the two images before and the two after
  // the reference in name order.
  std::vector<std::string> views;
  std::string rois_path;  // RoI JSON in input-image pixels (io/roi_json.h); empty = full image
  // Boxes with an outline keep depth on the outline only (pipeline.h RunOptions::mask_filter);
  // mask.png (16-bit labels) is written when any box has one.
  bool mask_filter = true;
  // Fixed depth range (metres); both 0 = from the sparse points the reference sees
  // (DepthRangeFromPoints: 2-98 percentiles, 10 % margin).
  double min_depth = 0.0, max_depth = 0.0;
  int ply_stride = 1;   // depth.ply holds every ply_stride-th pixel of rows and columns, [1, 64]
  std::string out_dir;  // created when missing
  depth::DepthOptions depth;  // min_depth / max_depth of it are set from the range above

  FieldError Validate() const;  // empty when valid, else the first field at fault
};

struct DepthRunResult {
  std::string reference;
  std::array<std::string, 4> views;  // ref-2, ref-1, ref+1, ref+2
  int num_rois = 0;
  std::string depth_range_source;   // "fixed" or how it was derived from the sparse points
  depth::DepthOptions options;      // as run (with the depth range)
  depth::DepthResult depth;         // maps at processing scale
  long long valid_pixels = 0;       // depth > 0
  long long ply_points = 0;         // points written to depth.ply
  long long masked_out_pixels = 0;  // depth pixels the mask filter set to 0
};

// Throws InputError (naming the file or the field) for invalid requests or inputs; writes nothing
// then.
DepthRunResult RunDepth(const DepthRequest& request);

}  // namespace skysweep::pipeline
