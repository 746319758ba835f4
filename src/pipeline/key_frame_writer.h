// One key-frame of a run on its way to the disk (the window's frame, the computed key-frame) and
// the writer of its folder OUT/<frame stem>/: rois.json, mask.png, depth.pfm, pictures,
// thumbnails for the report, change.json; written into a temporary folder and renamed.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "skysweep/change/change.h"
#include "skysweep/change/city_model.h"
#include "skysweep/core/camera.h"
#include "skysweep/core/image.h"
#include "skysweep/core/roi.h"
#include "skysweep/depth/depth_engine.h"
#include "skysweep/pipeline/pipeline.h"

namespace skysweep::pipeline {

// A frame of the window: the image at the depth resolution when frames are read reduced
// (ReadFrameImageForScale), with the camera of that size.
struct Frame {
  int index = 0;
  std::string name;
  int image_id = 0;
  Camera camera;
  ImageU8 image;
  int stored_width = 0, stored_height = 0;  // the file's size: RoI files and rois.json use it
  // A resumed run does not decode frames that only finished key-frames need: no image then.
};

// A computed key-frame on its way to the disk.
struct ComputedKeyFrame {
  Frame reference;
  std::vector<Roi> rois;  // stored-frame pixels
  depth::DepthResult result, full;
  KeyFrameSummary summary;
  // With a city model: the model's view at the depth resolution and the key-frame's evidence.
  std::optional<change::ModelView> model_view;
  change::KeyFrameChange change;
  change::KeyFrameMeasurement measurement;  // its depth view points into `result`
  std::string carried_state;  // what the run carries on after this key-frame (CarriedState)
};

// The width (px) of the report's thumbnails.
inline constexpr int kThumbnailWidth = 320;

// The folder name of a frame: its file name without the extension.
std::string FrameStem(const std::string& name);

struct KeyFrameWriteOptions {
  std::string out_dir;      // the run folder
  KeyFrameOutputs outputs;  // which files
  bool thumbnails = true;   // the report's thumbnails (and the pictures they are made from)
};

// Writes job's folder into options.out_dir (replacing one of the same name only once the new one
// is complete; nothing is left behind on failure) and adds its "write" timing to `k`. `city`:
// the city model the key-frame's change evidence refers to (null without one).
void WriteKeyFrameFolder(const ComputedKeyFrame& job, const KeyFrameWriteOptions& options,
                         const change::CityModel* city, KeyFrameSummary* k);

}  // namespace skysweep::pipeline
