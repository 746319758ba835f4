// The end-to-end job (`skysweep run`): for each key-frame of a sequence that has two frames on
// either side, detect buildings, estimate depth selectively inside the boxes (Ruf et al. 2018),
// and write per-key-frame results, a JSON summary and an HTML report.
//
// Output folder:
//   OUT/<key-frame name without extension>/  rois.json (boxes in stored-frame pixels, with their
//       building outlines when known), mask.png (when any box has an outline: 16-bit labels,
//       k = the k-th box of rois.json, 0 = no building), and as
//       chosen by RunOptions::outputs: detections.png (overlay), depth.pfm, depth.png (red near
//       -> blue far), confidence.pfm, points.ply (binary, RoI points with colour), and with
//       compare_full: depth_full.pfm, depth_full.png; with the report: thumb_*.jpg thumbnails
//   with a city model (RunOptions::city_model): change.json (per model building its label,
//       height change, level of detection; new-building candidates) and change.png (the labels
//       over the reference image) per key-frame, and OUT/changes.json (the labels fused over the
//       sequence, change/change.h)
//   OUT/summary.json   options, per-key-frame stage timings, RoI area share, totals (rewritten
//                      after key-frames - every one while that costs under a tenth of the time
//                      between rewrites - so an interrupted run leaves a consistent summary)
//   OUT/report.html    thumbnails linking to the key-frame files, a per-stage time chart
//                      (written at the end, also after Ctrl-C)
//   OUT/.skysweep/     what `resume` continues from: the recorded options, a journal of the
//                      finished key-frames, the state carried after the last (run_journal.h);
//                      and the lock that keeps a second run from writing into OUT
// Every file is written atomically; each key-frame folder appears complete or not at all, and is
// synced to the disk before the journal records it, so a kill or a power loss at any instant
// loses at most the key-frames being computed. A write that fails (a full disk, a file size
// limit, an I/O error) ends the run with an InputError naming the file and the reason; the
// finished key-frames stay, and `resume` continues once the cause is gone.
// Images, depth maps and overlays are at the depth resolution when depth.scale <= 1/2 (frames are
// then decoded at that size, JPEGs by DCT scaling), else at the stored size.
//
// Threads: with decode_ahead_frames > 0 a fixed sequence's next frames are decoded on a
// background thread, and with background_writes the previous key-frame's outputs are written on
// another, while the current key-frame computes. The outputs are byte-identical to the serial
// path (decode_ahead_frames = 0, background_writes = false).
#pragma once

#include <atomic>
#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <string>
#include <vector>

#include "skysweep/change/change.h"
#include "skysweep/core/error.h"
#include "skysweep/core/timer.h"
#include "skysweep/depth/depth_engine.h"
#include "skysweep/depth/depth_options.h"

namespace skysweep::pipeline {

enum class FollowMode {
  kOff,        // the whole sequence of the sparse model (name order), then stop
  kDirectory,  // watch the images folder for new frames (re-reading the sparse model as needed)
  kStdin,      // read image names, one per line, from standard input until EOF
};

const char* ToString(FollowMode mode);  // "off", "dir", "stdin"
std::optional<FollowMode> FollowModeFromString(const std::string& name);

// What is written per key-frame besides rois.json (always written).
struct KeyFrameOutputs {
  bool depth = true;       // depth.pfm (and depth_full.pfm)
  bool confidence = true;  // confidence.pfm
  bool ply = true;         // points.ply
  bool png = true;         // depth.png (and depth_full.png), colourised
  // detections.png: boxes and outlines drawn on the frame at its full size (the report's
  // thumbnail is written either way). Off by default: its PNG costs more than the other outputs
  // together (docs/sequences.md: the cost of each output).
  bool overlay = false;

  // Comma-separated names of the chosen outputs, e.g. "depth,confidence,ply,png,overlay".
  std::string ToString() const;
  // Parses such a list (at least one name; "all" = everything); empty when valid, else one line.
  static FieldError FromString(const std::string& list, KeyFrameOutputs* outputs);
};

struct RunOptions {
  std::string sparse_dir;  // COLMAP model (text or binary) with the cameras of all frames
  std::string images_dir;  // the frames, named as in the model
  std::string out_dir;     // created; existing key-frame folders of the same names are replaced
  // Continue an interrupted run into out_dir: the key-frames it finished are taken over (not
  // recomputed, their frames not decoded), the rest computed; the outputs are identical to an
  // uninterrupted run's. Refused (InputError naming the option) when an option that decides the
  // outputs differs from the interrupted run's; without an earlier run it starts afresh. false =
  // start afresh (key-frame folders are replaced as they are computed).
  bool resume = false;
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
  // RoIs carried between key-frames (detector runs only): the detector runs on every
  // detect_every-th key-frame, and whenever more than new_view_share of the key-frame's view lies
  // outside the view of the last key-frame it ran on; in between, each building's depth points of
  // the previous key-frame, projected into this one, give its box and outline. Every building
  // keeps a building_id across key-frames. detect_every 1 = the detector on every key-frame, no
  // carrying and no ids (the boxes of each key-frame its own). [1, 1000] and [0, 1]. Key-frame
  // jobs (key_frame_job.h) run in any order, so they detect as detect_every 1.
  int detect_every = 4;
  double new_view_share = 0.25;
  bool full = false;          // depth for the whole image, no detection
  bool compare_full = false;  // also compute the full-image depth and compare inside the RoIs
  // Building masks filter the depth: inside a box that has an outline (a detector with a mask
  // head, or RoI files with outlines) only the outline's pixels keep their depth (depth.pfm,
  // depth.png, confidence.pfm, points.ply; depth_full.* stays unfiltered). No effect on boxes
  // without outline.
  bool mask_filter = true;
  FollowMode follow = FollowMode::kOff;
  double follow_idle_timeout_s = 30.0;  // kDirectory: stop after this long without a new frame
  double follow_poll_s = 0.25;          // kDirectory: polling interval
  // kDirectory: when the run falls behind by more than this many finished frames, the oldest
  // waiting frames are skipped (each reported as a skipped frame) so it stays at most this many
  // frames late; 0 = every frame is processed, however late (the backlog waits on disk, so
  // memory does not grow either way). >= 0
  int follow_max_backlog = 0;
  // Fixed depth range (metres); both 0 = from the sparse points seen by each key-frame.
  double min_depth = 0.0, max_depth = 0.0;
  depth::DepthOptions depth;  // scale, planes, penalties, ...; min/max depth are set per frame
  int num_threads = 0;        // 0 = all cores; used by depth and detection
  bool write_report = true;
  KeyFrameOutputs outputs;  // files written per key-frame
  // Change detection against a city model (.obj or .gml, change/city_model.h) registered by
  // city_transform (transform.json; empty = the model is already in the sequence's frame). The
  // projected boxes of the model's visible buildings join each key-frame's RoIs, so buildings
  // that are gone or lower still get depth.
  std::string city_model;
  std::string city_transform;
  change::ChangeOptions change;
  // Depth processing scale of a run with a city model, (0, 1]; 0 = depth.scale as given. Change
  // detection compares roofs to the model within decimetres, and at half resolution the sweep
  // flattens untextured roofs (on the synthetic towns about 1 m too low), so a city model brings
  // full-resolution depth by default.
  double city_model_depth_scale = 1.0;
  // Fixed sequence (follow = kOff): frames decoded ahead on a background thread while a
  // key-frame computes, [0, 8]; 0 = each frame is decoded when the window needs it. Online
  // modes always decode a frame when it arrives (at most five frames held).
  int decode_ahead_frames = 2;
  // Write each key-frame's outputs on a background thread while the next one computes (at most
  // one finished key-frame waits to be written); false = write before going on.
  bool background_writes = true;

  FieldError Validate() const;  // empty when valid, else the first field at fault
  // The options as a run applies them (RunPipeline, MakeKeyFrameRunner): with a city model and
  // city_model_depth_scale > 0, depth.scale = city_model_depth_scale.
  RunOptions Resolved() const;
};

struct KeyFrameSummary {
  std::string name;
  int index = 0;  // position in the sequence
  int num_rois = 0;
  double roi_area_share = 0;  // share of the image's pixels inside >= 1 box
  // The RoIs' domains would have matched more cells than the whole image, so it was matched
  // (depth::DepthResult::matched_whole_image); false for --full runs.
  bool matched_whole_image = false;
  double min_depth = 0, max_depth = 0;
  // read (main thread: decoding, or waiting for the decode-ahead, since the previous key-frame),
  // detect, depth stages (prefixed "depth."), depth (their sum), write; ms
  StageTimings timings;
  double latency_ms = 0;     // detection + selective depth (what a key-frame costs online)
  double full_depth_ms = 0;  // --compare-full: full-image depth time
  double speedup = 0;        // full_depth_ms / selective depth time
  double agreement = 0;      // share of RoI pixels whose selective depth is within one
                             // plane step (of the full sweep, in inverse depth) of the full
  std::vector<depth::RoiSweep> roi_sweeps;  // per RoI: depth range, planes, step (depth_engine.h)
  int rois_with_outline = 0;                // boxes with a building outline (mask)
  long long masked_out_pixels = 0;          // depth pixels the mask filter set to 0
  // Where the RoIs came from: "detector" (every key-frame without carrying), "carried", or why
  // the detector ran on a carrying run ("first", "schedule", "new view", "nothing carried"); ""
  // for --full and RoI files.
  std::string rois_from;
  int num_carried = 0;            // RoIs carried from earlier key-frames
  std::vector<int> building_ids;  // per RoI (rois.json order); 0 = none
  int num_model_rois = 0;         // RoIs added from the city model
  // With a city model: model buildings per label in this key-frame (label -> count).
  std::vector<std::pair<std::string, int>> change_counts;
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
  change::ChangeSummary changes;  // with a city model: the labels fused over the sequence
  int frames_seen = 0;            // frames used (skipped ones not counted)
  std::vector<SkippedFrame> skipped_frames;  // online mode only
  bool interrupted = false;
  int resumed_key_frames = 0;  // taken over from the interrupted run (RunOptions::resume)
  double total_s = 0;
};

// Every field, by name (depth and change as their own JSON objects); from_json starts from the
// defaults, takes the keys given and refuses unknown ones (InputError naming the key).
void to_json(nlohmann::json& j, const RunOptions& o);
void from_json(const nlohmann::json& j, RunOptions& o);

// Runs the job. `stop` (may be nullptr) is polled between frames and stages: when it becomes
// true the run ends after writing what is finished (summary.interrupted = true).
RunSummary RunPipeline(const RunOptions& options, const std::atomic<bool>* stop = nullptr);

// The shipped detector: $SKYSWEEP_MODEL if set, else the first that exists of the file next to the
// installed binary (../share/skysweep/models/building_mobilenetv3.skym) or models/ of the source
// tree. Empty when none exists.
std::string DefaultModelPath();

}  // namespace skysweep::pipeline
