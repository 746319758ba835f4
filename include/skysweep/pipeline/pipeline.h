// The end-to-end job (`skysweep run`): for each key-frame of a sequence that has two frames on
// either side, detect buildings, estimate depth selectively inside the boxes (Ruf et al. 2018),
// and write per-key-frame results, a JSON summary and a self-contained HTML report.
//
// Output folder:
//   OUT/<key-frame name without extension>/  rois.json, detections.png (overlay), depth.pfm,
//       depth.png (red near -> blue far), confidence.pfm, points.ply (RoI points with colour),
//       and with --compare-full: depth_full.pfm, depth_full.png
//   OUT/summary.json   options, per-key-frame stage timings, RoI area share, totals (rewritten
//                      after every key-frame, so an interrupted run leaves a consistent summary)
//   OUT/report.html    images embedded (written at the end, also after Ctrl-C)
// Every file is written atomically; each key-frame folder appears complete or not at all.
#pragma once

#include <atomic>
#include <string>
#include <vector>

#include "skysweep/core/timer.h"
#include "skysweep/depth/depth_engine.h"
#include "skysweep/depth/depth_options.h"

namespace skysweep::pipeline {

enum class FollowMode {
  kOff,        // the whole sequence of the sparse model (name order), then stop
  kDirectory,  // watch the images folder for new frames (re-reading the sparse model as needed)
  kStdin,      // read image names, one per line, from standard input until EOF
};

struct RunOptions {
  std::string sparse_dir;  // COLMAP model (text or binary) with the cameras of all frames
  std::string images_dir;  // the frames, named as in the model
  std::string out_dir;     // created; existing key-frame folders of the same names are replaced
  // Detector model file; empty = the shipped model (DefaultModelPath()).
  std::string model_path;
  // Optional: a folder of RoI JSON files "<image name without extension>.json" used instead of
  // the detector (for builds without LibTorch, or boxes from elsewhere).
  std::string rois_dir;
  // Every key_every-th frame (counted from the first that has two predecessors) is a key-frame.
  int key_every = 1;
  // Detections with a score below this are not used. Default 0.5 (the paper displays > 0.8; a
  // lower threshold trades some wasted matching for fewer missed buildings). [0, 1)
  float score_threshold = 0.5f;
  // Detector input scale relative to the frame, [0, 8]; 0 = the model's own input size (frames
  // are resized so their long side is the size the model was trained for).
  double detect_scale = 0.0;
  bool full = false;          // depth for the whole image, no detection
  bool compare_full = false;  // also compute the full-image depth and compare inside the RoIs
  FollowMode follow = FollowMode::kOff;
  double follow_idle_timeout_s = 30.0;  // kDirectory: stop after this long without a new frame
  double follow_poll_s = 0.25;          // kDirectory: polling interval
  // Fixed depth range (metres); both 0 = from the sparse points seen by each key-frame.
  double min_depth = 0.0, max_depth = 0.0;
  depth::DepthOptions depth;  // scale, planes, penalties, ...; min/max depth are set per frame
  int num_threads = 0;        // 0 = all cores; used by depth and detection
  bool write_report = true;

  std::string Validate() const;  // empty when valid, else one line naming the field
};

struct KeyFrameSummary {
  std::string name;
  int index = 0;                  // position in the sequence
  int num_rois = 0;
  double roi_area_share = 0;      // share of the image's pixels inside >= 1 box
  double min_depth = 0, max_depth = 0;
  StageTimings timings;           // detect, depth stages (prefixed "depth."), write; ms
  double latency_ms = 0;          // detection + selective depth (what a key-frame costs online)
  double full_depth_ms = 0;       // --compare-full: full-image depth time
  double speedup = 0;             // full_depth_ms / selective depth time
  double agreement = 0;           // share of RoI pixels whose selective depth is within one
                                  // plane step (of the full sweep, in inverse depth) of the full
  std::vector<depth::RoiSweep> roi_sweeps;  // per RoI: depth range, planes, step (depth_engine.h)
};

// Online mode (follow != kOff): a frame that cannot be used (not decodable, truncated, deleted
// before it was read, no camera in the model, or arriving a second time) is reported once (a
// warning and an entry in summary.json) and skipped; the run goes on. A fixed sequence fails.
struct SkippedFrame {
  std::string name;
  std::string reason;  // one line naming the file
};

struct RunSummary {
  std::vector<KeyFrameSummary> key_frames;
  int frames_seen = 0;                       // frames used (skipped ones not counted)
  std::vector<SkippedFrame> skipped_frames;  // online mode only
  bool interrupted = false;
  double total_s = 0;
};

// Runs the job. `stop` (may be nullptr) is polled between frames and stages: when it becomes
// true the run ends after writing what is finished (summary.interrupted = true).
RunSummary RunPipeline(const RunOptions& options, const std::atomic<bool>* stop = nullptr);

// The shipped detector: $SKYSWEEP_MODEL if set, else the first that exists of the file next to the
// installed binary (../share/skysweep/models/building_mobilenetv3.skym) or models/ of the source
// tree. Empty when none exists.
std::string DefaultModelPath();

}  // namespace skysweep::pipeline
