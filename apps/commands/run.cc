// `skysweep run`: the end-to-end job. Parses options into pipeline::RunOptions and calls
// pipeline::RunPipeline. Ctrl-C asks the pipeline to stop after the current stage: finished
// key-frames, summary.json and report.html stay intact; a second Ctrl-C exits at once.
#include <CLI/CLI.hpp>
#include <csignal>
#include <iostream>

#include "commands/cli_parse.h"
#include "commands/commands.h"
#include "skysweep/core/error.h"
#include "skysweep/core/logging.h"
#include "skysweep/pipeline/pipeline.h"

namespace skysweep::apps {
namespace {

std::atomic<bool> g_stop{false};

extern "C" void OnInterrupt(int) {
  if (g_stop.exchange(true)) std::_Exit(130);  // second Ctrl-C: leave now
}

// What the flags fill besides RunOptions itself.
struct RunFlags {
  std::string follow;
  DepthFlags depth;
  bool no_report = false;
  std::string outputs;
  bool serial_writes = false;
};

void AddRunFlags(CLI::App& app, pipeline::RunOptions* o, RunFlags* f) {
  app.add_option("--sparse", o->sparse_dir, "COLMAP sparse model (text or binary)")->required();
  app.add_option("--images", o->images_dir, "folder with the frames named in the model")
      ->required();
  app.add_option("--out", o->out_dir, "output folder (created)")->required();
  app.add_flag("--resume", o->resume,
               "continue an interrupted run into --out: its finished key-frames are kept, the "
               "rest computed (refused when an option that decides the outputs differs)");
  app.add_option("--model", o->model_path, "detector model (default: the shipped model)");
  app.add_option("--rois-dir", o->rois_dir,
                 "use RoI files DIR/<frame>.json instead of the detector");
  app.add_option("--key-every", o->key_every, "every N-th frame is a key-frame")
      ->capture_default_str();
  app.add_option("--score-threshold", o->score_threshold, "minimum detection score")
      ->capture_default_str();
  app.add_option("--detect-scale", o->detect_scale,
                 "detector input scale; 0 = the model's input size")
      ->capture_default_str();
  app.add_option("--detect-every", o->detect_every,
                 "run the detector on every N-th key-frame and when new ground enters the view; "
                 "in between, buildings are carried from the previous key-frame's depth "
                 "(1 = detect on every key-frame)")
      ->capture_default_str();
  app.add_option("--new-view-share", o->new_view_share,
                 "also detect when more than this share of the view was outside the last "
                 "detected key-frame's view [0, 1]")
      ->capture_default_str();
  app.add_flag("--full", o->full, "depth for the whole image, no detection");
  app.add_flag("--compare-full", o->compare_full,
               "also compute full-image depth: speed-up and agreement inside the RoIs");
  app.add_flag("--mask-filter,!--no-mask-filter", o->mask_filter,
               "inside boxes with a building outline (a model with masks, or RoI files with "
               "outlines) keep depth on the outline only (default on)");
  app.add_option("--follow", f->follow,
                 "online mode: 'dir' watches --images for new frames, 'stdin' reads frame names "
                 "from standard input")
      ->check(CLI::IsMember({"dir", "stdin"}));
  app.add_option("--idle-timeout", o->follow_idle_timeout_s,
                 "--follow dir: stop after this many seconds without a new frame")
      ->capture_default_str();
  app.add_option("--max-backlog", o->follow_max_backlog,
                 "--follow dir: when more than N finished frames wait, skip the oldest (each "
                 "reported) to stay at most N frames behind; 0 = process every frame")
      ->capture_default_str();
  AddDepthFlags(app, &o->depth, &o->num_threads, &f->depth);
  app.add_flag("--no-report", f->no_report, "do not write report.html");
  f->outputs = o->outputs.ToString();
  app.add_option("--outputs", f->outputs,
                 "files per key-frame besides rois.json: comma-separated depth (depth.pfm), "
                 "confidence, ply (points.ply), png (colourised depth), overlay (detections.png), "
                 "or all")
      ->capture_default_str();
  app.add_option("--decode-ahead", o->decode_ahead_frames,
                 "frames decoded ahead on a background thread (fixed sequences; 0 = none)")
      ->capture_default_str();
  app.add_option("--city-model", o->city_model,
                 "city model (.obj with one group per building, or CityGML .gml): label each "
                 "building unchanged / demolished / height_changed / new (change.json, change.png, "
                 "changes.json); depth then runs at --scale 1 unless --scale is given");
  app.add_option("--city-transform", o->city_transform,
                 "transform.json registering the city model to the sparse model's frame "
                 "(default: the model is in that frame)");
  app.add_option("--change-min-lod", o->change.min_lod_m,
                 "smallest height change reported, metres (the level of detection's floor)")
      ->capture_default_str();
  app.add_flag("--change-in-plan,!--change-along-rays", o->change.compare_in_plan,
               "compare measured and model heights in plan (inside footprints; default) or along "
               "the rays of the model's roof pixels");
  app.add_flag("--serial-writes", f->serial_writes,
               "write each key-frame's outputs before computing the next (default: in the "
               "background; the files are the same)");
}

// The flags' values into `o`; false (after one line on stderr) when they do not parse.
bool ApplyRunFlags(const CLI::App& app, const RunFlags& f, pipeline::RunOptions* o) {
  if (!f.follow.empty()) o->follow = *pipeline::FollowModeFromString(f.follow);  // checked by CLI11
  f.depth.Apply(&o->depth, &o->min_depth, &o->max_depth);
  // A city model brings full-resolution depth (RunOptions::city_model_depth_scale) unless --scale
  // says otherwise.
  if (app.count("--scale") > 0) o->city_model_depth_scale = 0;
  o->write_report = !f.no_report;
  o->background_writes = !f.serial_writes;
  if (const FieldError e = pipeline::KeyFrameOutputs::FromString(f.outputs, &o->outputs);
      !e.empty()) {
    std::cerr << "skysweep run: error: --" << e.field << " " << e.detail << "\n";
    return false;
  }
  return true;
}

// The fields of RunOptions as the flags that set them (WithFlagNames).
const FieldFlags& RunFieldFlags() {
  static const FieldFlags kFlags = WithDepthFieldFlags({
      {"sparse_dir", "--sparse"},
      {"images_dir", "--images"},
      {"out_dir", "--out"},
      {"resume", "--resume"},
      {"model_path", "--model"},
      {"rois_dir", "--rois-dir"},
      {"key_every", "--key-every"},
      {"score_threshold", "--score-threshold"},
      {"detect_scale", "--detect-scale"},
      {"detect_every", "--detect-every"},
      {"new_view_share", "--new-view-share"},
      {"full", "--full"},
      {"compare_full", "--compare-full"},
      {"mask_filter", "--mask-filter"},
      {"follow", "--follow"},
      {"follow_idle_timeout_s", "--idle-timeout"},
      {"follow_max_backlog", "--max-backlog"},
      {"outputs", "--outputs"},
      {"decode_ahead_frames", "--decode-ahead"},
      {"city_model", "--city-model"},
      {"city_transform", "--city-transform"},
      {"change.min_lod_m", "--change-min-lod"},
      {"change.compare_in_plan", "--change-in-plan"},
  });
  return kFlags;
}

void PrintRunSummary(const pipeline::RunOptions& o, const pipeline::RunSummary& s) {
  double latency = 0, full = 0;
  for (const auto& k : s.key_frames) {
    latency += k.latency_ms;
    full += k.full_depth_ms;
  }
  const double n = std::max<std::size_t>(1, s.key_frames.size());
  std::cout << "skysweep run: " << s.key_frames.size() << " key-frames of " << s.frames_seen
            << " frames in " << s.total_s << " s; mean latency " << latency / n << " ms";
  if (s.resumed_key_frames > 0) {
    std::cout << " (" << s.resumed_key_frames << " key-frames finished before the resume)";
  }
  if (o.compare_full) std::cout << ", mean full-image depth " << full / n << " ms";
  std::cout << (s.interrupted ? " (interrupted)" : "") << "\n";
  if (!o.city_model.empty()) {
    using change::ChangeLabel;
    const change::ChangeSummary& c = s.changes;
    std::cout << "changes: " << c.Count(ChangeLabel::kUnchanged) << " unchanged, "
              << c.Count(ChangeLabel::kDemolished) << " demolished, "
              << c.Count(ChangeLabel::kHeightChanged) << " height changed, "
              << c.Count(ChangeLabel::kNew) << " new, " << c.Count(ChangeLabel::kUnobserved)
              << " unobserved -> " << o.out_dir << "/changes.json\n";
  }
  std::cout << "summary: " << o.out_dir << "/summary.json\n";
  if (o.write_report) std::cout << "report:  " << o.out_dir << "/report.html\n";
}

}  // namespace

int RunRunCommand(int argc, char** argv) {
  pipeline::RunOptions o;
  CLI::App app{
      "Building-aware selective depth for a sequence: for each key-frame with two frames on "
      "either side, detect buildings, estimate depth inside the boxes, write results, summary and "
      "an HTML report.",
      "skysweep run"};
  RunFlags flags;
  AddRunFlags(app, &o, &flags);
  if (const int code = ParseCommandLine(app, argc, argv, "run"); code >= 0) return code;
  if (!ApplyRunFlags(app, flags, &o)) return 2;
  g_stop = false;
  std::signal(SIGINT, OnInterrupt);
  std::signal(SIGTERM, OnInterrupt);
  // A file size limit (ulimit -f) then fails the write (EFBIG), which ends the run with a line
  // naming the file, instead of killing the process mid-write.
  std::signal(SIGXFSZ, SIG_IGN);
  const pipeline::RunSummary s =
      WithFlagNames(RunFieldFlags(), [&] { return pipeline::RunPipeline(o, &g_stop); });
  std::signal(SIGINT, SIG_DFL);
  std::signal(SIGTERM, SIG_DFL);
  PrintRunSummary(o, s);
  return s.interrupted ? 130 : 0;
}

}  // namespace skysweep::apps
