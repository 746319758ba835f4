// Where a key-frame's RoIs come from: the detector, a folder of RoI files, or nothing (--full).
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "skysweep/core/image.h"
#include "skysweep/core/roi.h"

namespace skysweep::pipeline {

class RoiSource {
 public:
  virtual ~RoiSource() = default;
  // Boxes in the pixel coordinates of the stored frame (frame_width x frame_height), highest
  // score first. `image` is the frame, possibly read below its stored size.
  virtual std::vector<Roi> Find(const std::string& image_name, ImageView<const std::uint8_t> image,
                                int frame_width, int frame_height) = 0;
  virtual std::string Describe() const = 0;
  // Readies the source for images of width x height taken from frames of frame_width x
  // frame_height (as Find will get them): the detector creates its network's kernels for that
  // input shape. Runs on a thread of its own while no other call is made to the source.
  virtual void Prepare(int width, int height, int frame_width, int frame_height) {
    (void)width;
    (void)height;
    (void)frame_width;
    (void)frame_height;
  }
  // The long side (px) the source needs a stored_width x stored_height frame at to find its boxes
  // as well as at the stored size; 0 = any size (the boxes do not come from the pixels).
  virtual int NeededLongSide(int stored_width, int stored_height) const {
    (void)stored_width;
    (void)stored_height;
    return 0;
  }
};

// `roi` (in the pixels of an image of from_width x from_height) in the pixels of the same image
// at to_width x to_height (pixel edges map to pixel edges, core/camera.h).
inline Roi RoiResized(const Roi& roi, int from_width, int from_height, int to_width,
                      int to_height) {
  const double sx = static_cast<double>(to_width) / from_width;
  const double sy = static_cast<double>(to_height) / from_height;
  return roi.Scaled(sx, sy).Clipped(to_width, to_height);
}

// RoiResized of every box of a list.
inline std::vector<Roi> RoisResized(const std::vector<Roi>& rois, int from_width, int from_height,
                                    int to_width, int to_height) {
  std::vector<Roi> out;
  out.reserve(rois.size());
  for (const Roi& r : rois)
    out.push_back(RoiResized(r, from_width, from_height, to_width, to_height));
  return out;
}

// The detector (InputError when the build has no LibTorch or the model cannot be loaded).
std::unique_ptr<RoiSource> MakeDetectorRoiSource(const std::string& model_path,
                                                 float score_threshold, double scale,
                                                 int num_threads);
// DIR/<name without extension>.json per image (io/roi_json.h); boxes below the threshold dropped.
std::unique_ptr<RoiSource> MakeFileRoiSource(const std::string& dir, float score_threshold);

}  // namespace skysweep::pipeline
