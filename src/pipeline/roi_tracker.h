// Buildings carried from key-frame to key-frame by geometry: each building's masked depth points
// (world frame) project into the next key-frame's camera; their convex hull, widened by a margin,
// is its outline there, and the hull together with its last box (corners placed at the points'
// median depth, so the parts without depth keep their extent) gives its box. Every building keeps
// an id across key-frames; a new detection that overlaps a carried building takes its id. The
// tracker also decides when the detector must run: on a schedule and whenever new ground has
// entered the view.
//
// Coordinates: boxes and outlines are in the pixels of the stored frame (the camera passed to
// Predict); depth results come with their own camera (the depth resolution).
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "skysweep/core/camera.h"
#include "skysweep/core/image.h"
#include "skysweep/core/roi.h"

namespace skysweep::pipeline {

struct RoiTrackerOptions {
  // The detector runs on every detect_every-th key-frame (1 = every key-frame). >= 1
  int detect_every = 4;
  // ... and on any key-frame whose view is more than this share outside the view of the last
  // key-frame that ran the detector (judged on a plane at the key-frame's mean depth). [0, 1]
  double new_view_share = 0.25;
  int point_step_px = 3;   // grid step of the depth pixels kept per building (depth pixels), >= 1
  double margin_px = 6.0;  // a carried box and outline grow by this on every side (stored px)
  int min_points = 12;     // a building with fewer points inside the frame is not carried
  // A building whose depth is empty in this many key-frames in a row is dropped. >= 1
  int max_misses = 2;
  // A detection takes a carried building's id when their IoU is at least this, or when this share
  // of the smaller box lies in both. (0, 1]
  double match_iou = 0.3;
};

// Why the detector runs on a key-frame (or not).
enum class DetectReason { kNone, kFirst, kSchedule, kNewView, kNothingCarried };
const char* ToString(DetectReason reason);

class RoiTracker {
 public:
  explicit RoiTracker(const RoiTrackerOptions& options);

  // The carried buildings projected into `camera`'s image (boxes flagged carried, with their
  // building_id and outline; score = the score of the building's last detection).
  std::vector<Roi> Predict(const Camera& camera) const;
  // Whether the detector must run on the key-frame seen by `camera` (mean_depth: metres, > 0).
  // `carried` is what Predict returned for it.
  DetectReason NeedsDetection(const Camera& camera, double mean_depth,
                              const std::vector<Roi>& carried) const;
  // Merges the detector's boxes with the carried ones: a detection matched to a carried building
  // takes its id and replaces its box; other detections get new ids; carried buildings no
  // detection matched stay as they are. Highest score first, detections before carried boxes.
  std::vector<Roi> Merge(const std::vector<Roi>& detected, const std::vector<Roi>& carried);
  // Records that the detector ran on the key-frame seen by `camera`.
  void DetectorRan(const Camera& camera);
  // Takes each box's depth points (pixels with depth > 0 inside its outline, or its box without
  // one, on the point grid) as its building's new points. rois: stored-frame pixels of an image
  // of stored_width x stored_height; depth and depth_camera: the depth map and its camera.
  void Update(const std::vector<Roi>& rois, int stored_width, int stored_height,
              ImageView<const float> depth, const Camera& depth_camera);

  int num_buildings() const { return static_cast<int>(buildings_.size()); }

  // Everything the tracker carries to the next key-frame, as bytes (core/state_bytes.h), and
  // back: a tracker restored from SaveState() continues exactly as the one that saved it.
  std::string SaveState() const;
  void LoadState(std::string_view bytes, const std::string& source);

 private:
  struct Building {
    int id = 0;
    float score = 1.0f;
    std::vector<Vector3d> points;   // world frame
    std::vector<Vector3d> corners;  // its last box's corners at the points' median depth, world
    int misses = 0;
  };
  Building* Find(int id);

  RoiTrackerOptions options_;
  std::vector<Building> buildings_;
  int next_id_ = 1;
  int since_detection_ = -1;  // key-frames since the detector last ran; -1 = never
  Camera detection_camera_;   // the camera of that key-frame
};

// Share of `camera`'s view (a grid of pixels on the plane at z-depth `depth`) that falls outside
// the image of `previous`. 1 when nothing projects.
double ShareOutsideView(const Camera& camera, double depth, const Camera& previous);

}  // namespace skysweep::pipeline
