// End-to-end selective depth for image sequences (Ruf et al. 2018, Sec. 3 and Fig. 5): key-frame
// scheduling, detection, selective plane-sweep depth, outputs and report. Frames are held in a
// window of at most five (the bundle being completed), so memory does not grow with the sequence.
#include "skysweep/pipeline/pipeline.h"

#include <unistd.h>

#include <cmath>
#include <deque>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <set>
#include <sstream>

#include "frame_feed.h"
#include "frame_input.h"
#include "key_frame_runner.h"
#include "roi_source.h"
#include "skysweep/core/error.h"
#include "skysweep/core/logging.h"
#include "skysweep/core/parallel.h"
#include "skysweep/core/progress.h"
#include "skysweep/depth/depth_engine.h"
#include "skysweep/io/depth_io.h"
#include "skysweep/io/image_io.h"
#include "skysweep/io/point_cloud.h"
#include "skysweep/io/roi_json.h"
#include "skysweep/io/sparse_model.h"
#include "skysweep/pipeline/key_frames.h"
#include "skysweep/pipeline/report.h"

namespace skysweep::pipeline {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct Frame {
  int index = 0;
  std::string name;
  int image_id = 0;
  Camera camera;
  ImageU8 image;
};

std::string FrameStem(const std::string& name) { return fs::path(name).stem().string(); }

std::string Fixed(double v, int digits) {
  std::ostringstream s;
  s.setf(std::ios::fixed);
  s.precision(digits);
  s << v;
  return s.str();
}

json TimingsToJson(const StageTimings& t) {
  json j = json::object();
  for (const auto& [name, ms] : t.stages) j[name] = ms;
  return j;
}

json KeyFrameToJson(const KeyFrameSummary& k) {
  return json{{"name", k.name},
              {"index", k.index},
              {"num_rois", k.num_rois},
              {"roi_area_share", k.roi_area_share},
              {"depth_range", {k.min_depth, k.max_depth}},
              {"timings_ms", TimingsToJson(k.timings)},
              {"latency_ms", k.latency_ms},
              {"full_depth_ms", k.full_depth_ms},
              {"selective_speedup", k.speedup},
              {"agreement_within_one_plane", k.agreement}};
}

// Loads the sparse model and finds frames' cameras; re-reads the model when an unknown frame
// arrives (online mode: the model grows with the sequence).
class CameraCatalog {
 public:
  explicit CameraCatalog(std::string dir) : dir_(std::move(dir)) { Reload(); }
  void Reload() { model_ = ReadSparseModel(dir_); }
  const SparseModel& model() const { return model_; }
  // nullptr when the model has no such image (after one reload).
  const ColmapImage* Find(const std::string& name) {
    if (const ColmapImage* img = model_.FindImage(name)) return img;
    Reload();
    return model_.FindImage(name);
  }

 private:
  std::string dir_;
  SparseModel model_;
};

class Runner {
 public:
  Runner(const RunOptions& options, const std::atomic<bool>* stop)
      : options_(options), stop_(stop), catalog_(options.sparse_dir) {}

  RunSummary Run();

  // Key-frame jobs (key_frame_job.h): one key-frame per call, the run files written on request.
  void PrepareJob(std::shared_ptr<RoiSource> roi_source);
  std::vector<std::string> SequenceNames() const { return catalog_.model().ImageNamesInOrder(); }
  KeyFrameSummary RunKeyFrame(int reference_index);
  void WriteRunFiles(const std::vector<KeyFrameSummary>& key_frames, double total_s);

 private:
  bool Stopped() const { return stop_ != nullptr && stop_->load(); }
  Frame LoadFrame(int index, const std::string& name);
  // Online mode: the frame, or nullopt after reporting why it is skipped.
  std::optional<Frame> TryLoadFollowedFrame(int index, const std::string& name);
  void ProcessKeyFrame(const BundleIndices& indices, const std::deque<Frame>& window);
  // The steps of ProcessKeyFrame; each fills its part of the key-frame summary `k`.
  depth::DepthRange DepthRangeOf(const Frame& ref);
  std::vector<Roi> FindRois(const Frame& ref, KeyFrameSummary* k);
  depth::DepthEngine* Engine(const depth::DepthRange& range);
  depth::DepthResult SelectiveDepth(const Bundle& bundle, const std::vector<Roi>& rois,
                                    const depth::DepthRange& range, KeyFrameSummary* k);
  depth::DepthResult CompareWithFull(const Bundle& bundle, const depth::DepthResult& selective,
                                     const depth::DepthRange& range, KeyFrameSummary* k);
  ReportFrame WriteKeyFrame(const Frame& ref, const std::vector<Roi>& rois,
                            const depth::DepthResult& result, const depth::DepthResult& full,
                            KeyFrameSummary* k) const;
  std::vector<std::pair<std::string, std::string>> ReportFacts(const KeyFrameSummary& k) const;
  void WriteSummary() const;
  void WriteReport() const;
  json OptionsJson() const;
  void CreateRoiSource();

  const RunOptions& options_;
  const std::atomic<bool>* stop_;
  CameraCatalog catalog_;
  std::shared_ptr<RoiSource> roi_source_;
  std::unique_ptr<depth::DepthEngine> engine_;
  RunSummary summary_;
  std::set<std::string> arrived_;  // online mode: names seen so far (used or skipped)
  std::vector<ReportFrame> report_frames_;
  Timer total_timer_;
  bool job_mode_ = false;  // PrepareJob: no summary per key-frame, wall time given by the caller
  double job_total_s_ = 0;
};

Frame Runner::LoadFrame(int index, const std::string& name) {
  const ColmapImage* img = catalog_.Find(name);
  SKYSWEEP_REQUIRE(img != nullptr)
      << options_.sparse_dir << ": no camera for image '" << name << "'";
  Frame f;
  f.index = index;
  f.name = name;
  f.image_id = img->id;
  f.camera = catalog_.model().CameraOf(img->id);
  f.image = ReadFrameImage(options_.images_dir, name, f.camera, options_.sparse_dir);
  return f;
}

std::optional<Frame> Runner::TryLoadFollowedFrame(int index, const std::string& name) {
  std::string reason;
  if (!arrived_.insert(name).second) {
    reason = name + ": arrived again; the first arrival was already taken";
  } else {
    try {
      return LoadFrame(index, name);
    } catch (const InputError& e) {
      reason = e.what();
    }
  }
  SKYSWEEP_LOG(kWarning) << "skipping frame " << name << ": " << reason;
  summary_.skipped_frames.push_back({name, reason});
  return std::nullopt;
}

json Runner::OptionsJson() const {
  json depth_opts = json::parse(depth::ToJsonString(options_.depth));
  return json{{"sparse_dir", options_.sparse_dir},
              {"images_dir", options_.images_dir},
              {"rois", roi_source_ ? roi_source_->Describe() : std::string("none (full image)")},
              {"key_every", options_.key_every},
              {"score_threshold", options_.score_threshold},
              {"detect_scale", options_.detect_scale},
              {"full", options_.full},
              {"compare_full", options_.compare_full},
              {"fixed_depth_range", {options_.min_depth, options_.max_depth}},
              {"num_threads", ResolveNumThreads(options_.num_threads)},
              {"simd", depth::ActiveSimdLevel()},
              {"depth", depth_opts}};
}

void Runner::WriteSummary() const {
  json frames = json::array();
  double latency = 0, full = 0, share = 0;
  for (const auto& k : summary_.key_frames) {
    frames.push_back(KeyFrameToJson(k));
    latency += k.latency_ms;
    full += k.full_depth_ms;
    share += k.roi_area_share;
  }
  const double n = std::max<std::size_t>(1, summary_.key_frames.size());
  json skipped = json::array();
  for (const auto& f : summary_.skipped_frames)
    skipped.push_back({{"name", f.name}, {"reason", f.reason}});
  json j{{"options", OptionsJson()},
         {"frames_seen", summary_.frames_seen},
         {"skipped_frames", skipped},
         {"key_frames", frames},
         {"interrupted", summary_.interrupted},
         {"totals",
          {{"key_frames", summary_.key_frames.size()},
           {"wall_s", job_mode_ ? job_total_s_ : total_timer_.ElapsedSeconds()},
           {"mean_latency_ms", latency / n},
           {"mean_full_depth_ms", full / n},
           {"mean_roi_area_share", share / n}}}};
  const std::string path = (fs::path(options_.out_dir) / "summary.json").string();
  WriteFileAtomically(path, [&](const std::string& tmp) {
    std::ofstream out(tmp);
    out << j.dump(2) << '\n';
    SKYSWEEP_REQUIRE(out.good()) << "cannot write " << path;
  });
}

void Runner::WriteReport() const {
  if (!options_.write_report) return;
  double latency = 0, share = 0;
  for (const auto& k : summary_.key_frames) {
    latency += k.latency_ms;
    share += k.roi_area_share;
  }
  const double n = std::max<std::size_t>(1, summary_.key_frames.size());
  std::vector<std::pair<std::string, std::string>> totals = {
      {"sequence", options_.images_dir},
      {"frames seen", std::to_string(summary_.frames_seen)},
      {"key-frames",
       std::to_string(summary_.key_frames.size()) + (summary_.interrupted ? " (interrupted)" : "")},
      {"RoIs from", roi_source_ ? roi_source_->Describe() : "none (full image)"},
      {"mean latency per key-frame", Fixed(latency / n, 0) + " ms (detection + selective depth)"},
      {"mean RoI area share", Fixed(100 * share / n, 1) + " %"},
      {"threads / SIMD",
       std::to_string(ResolveNumThreads(options_.num_threads)) + " / " + depth::ActiveSimdLevel()}};
  ReportOptions ro;
  ro.title = "skysweep run: " + fs::path(options_.images_dir).filename().string();
  const std::string html = RenderHtmlReport(report_frames_, totals, ro);
  const std::string path = (fs::path(options_.out_dir) / "report.html").string();
  WriteFileAtomically(path, [&](const std::string& tmp) {
    std::ofstream out(tmp);
    out << html;
    SKYSWEEP_REQUIRE(out.good()) << "cannot write " << path;
  });
}

ImageU8 Downscaled(const ImageU8& image, int max_width) {
  if (image.empty() || image.width() <= max_width) return image;
  // Nearest-neighbour decimation is enough for a preview; the report re-encodes it.
  const double f = static_cast<double>(max_width) / image.width();
  const int w = max_width, h = std::max(1, static_cast<int>(std::lround(image.height() * f)));
  ImageU8 out(w, h, image.channels());
  for (int y = 0; y < h; ++y) {
    const int sy = std::min(image.height() - 1, static_cast<int>((y + 0.5) / f));
    for (int x = 0; x < w; ++x) {
      const int sx = std::min(image.width() - 1, static_cast<int>((x + 0.5) / f));
      for (int c = 0; c < image.channels(); ++c) out(x, y, c) = image(sx, sy, c);
    }
  }
  return out;
}

const Frame& FrameAt(const std::deque<Frame>& window, int index) {
  for (const Frame& f : window) {
    if (f.index == index) return f;
  }
  SKYSWEEP_CHECK(false) << "frame " << index << " not in the window";
  return window.front();
}

// The key-frame's bundle; the views refer to the frames of the window.
Bundle AssembleBundle(const BundleIndices& indices, const std::deque<Frame>& window) {
  auto view_of = [&](int index) {
    const Frame& f = FrameAt(window, index);
    return BundleView{f.name, f.camera, f.image.view()};
  };
  Bundle bundle;
  bundle.reference = view_of(indices.reference);
  for (int i = 0; i < Bundle::kNumMatching; ++i) bundle.matching[i] = view_of(indices.matching[i]);
  return bundle;
}

// Share of the pixels inside the RoIs (plane_index >= 0 in `selective`) whose plane index is
// within one plane of the full-image result.
double AgreementInRois(const depth::DepthResult& selective, const depth::DepthResult& full) {
  long long in_roi = 0, agree = 0;
  for (int y = 0; y < selective.plane_index.height(); ++y) {
    for (int x = 0; x < selective.plane_index.width(); ++x) {
      const float ps = selective.plane_index(x, y);
      if (ps < 0) continue;
      ++in_roi;
      const float pf = full.plane_index(x, y);
      if (pf >= 0 && std::abs(ps - pf) <= 1.0f) ++agree;
    }
  }
  return in_roi > 0 ? static_cast<double>(agree) / in_roi : 0;
}

// The result of a key-frame without RoIs: nothing to match, an empty depth map.
depth::DepthResult EmptyDepth(const Camera& camera, double scale) {
  depth::DepthResult result;
  const Camera cam = camera.Scaled(scale);
  result.camera = cam;
  result.depth.Reset(cam.width(), cam.height());
  result.confidence.Reset(cam.width(), cam.height());
  result.plane_index.Reset(cam.width(), cam.height());
  result.plane_index.Fill(-1.0f);
  result.roi_area_share = 0;
  return result;
}

depth::DepthRange Runner::DepthRangeOf(const Frame& ref) {
  if (options_.min_depth > 0) return {options_.min_depth, options_.max_depth};
  return DepthRangeOfImage(catalog_.model(), options_.sparse_dir, ref.image_id, ref.name,
                           ref.camera);
}

std::vector<Roi> Runner::FindRois(const Frame& ref, KeyFrameSummary* k) {
  std::vector<Roi> rois;
  if (roi_source_) {
    Timer t;
    rois = roi_source_->Find(ref.name, ref.image.view());
    k->timings.Add("detect", t.ElapsedMs());
  }
  k->num_rois = static_cast<int>(rois.size());
  return rois;
}

// One engine serves the whole sequence (its buffers are sized once); only the depth range
// changes per key-frame.
depth::DepthEngine* Runner::Engine(const depth::DepthRange& range) {
  if (!engine_) {
    depth::DepthOptions o = options_.depth;
    o.num_threads = options_.num_threads;
    o.min_depth = range.min_depth;
    o.max_depth = range.max_depth;
    engine_ = depth::DepthEngine::Create(o);
  } else {
    engine_->SetDepthRange(range.min_depth, range.max_depth);
  }
  return engine_.get();
}

depth::DepthResult Runner::SelectiveDepth(const Bundle& bundle, const std::vector<Roi>& rois,
                                          const depth::DepthRange& range, KeyFrameSummary* k) {
  depth::DepthResult result;
  double ms = 0;
  if (options_.full || !rois.empty()) {
    Timer t;
    result = Engine(range)->Run(bundle, options_.full ? std::vector<Roi>{} : rois);
    ms = t.ElapsedMs();
    for (const auto& [stage, stage_ms] : result.timings.stages) {
      k->timings.Add("depth." + stage, stage_ms);
    }
  } else {
    result = EmptyDepth(bundle.reference.camera, options_.depth.scale);
  }
  k->roi_area_share = result.roi_area_share;
  k->timings.Add("depth", ms);
  k->latency_ms = k->timings.Get("detect") + ms;
  return result;
}

depth::DepthResult Runner::CompareWithFull(const Bundle& bundle,
                                           const depth::DepthResult& selective,
                                           const depth::DepthRange& range, KeyFrameSummary* k) {
  depth::DepthResult full;
  if (!options_.compare_full || options_.full || Stopped()) return full;
  Timer t;
  full = Engine(range)->Run(bundle, {});
  k->full_depth_ms = t.ElapsedMs();
  const double selective_ms = k->timings.Get("depth");
  k->speedup = selective_ms > 0 ? k->full_depth_ms / selective_ms : 0;
  k->agreement = AgreementInRois(selective, full);
  return full;
}

ReportFrame Runner::WriteKeyFrame(const Frame& ref, const std::vector<Roi>& rois,
                                  const depth::DepthResult& result, const depth::DepthResult& full,
                                  KeyFrameSummary* k) const {
  // Into a temporary folder, renamed when complete.
  Timer write_timer;
  const fs::path final_dir = fs::path(options_.out_dir) / FrameStem(ref.name);
  const fs::path tmp_dir = fs::path(options_.out_dir) /
                           ("." + FrameStem(ref.name) + ".tmp-" + std::to_string(::getpid()));
  std::error_code ec;
  fs::remove_all(tmp_dir, ec);
  EnsureDirectory(tmp_dir.string());
  ReportFrame rf;
  try {
    RoiList list;
    list.image = ref.name;
    list.width = ref.image.width();
    list.height = ref.image.height();
    list.rois = rois;
    WriteRoiJson((tmp_dir / "rois.json").string(), list);
    const ImageU8 overlay = DrawRoiOverlay(ref.image.view(), rois);
    WriteImage((tmp_dir / "detections.png").string(), overlay.view());
    WritePfm((tmp_dir / "depth.pfm").string(), result.depth.view());
    WritePfm((tmp_dir / "confidence.pfm").string(), result.confidence.view());
    // One colour range for the selective and the full map so they can be compared.
    DepthColorRange range;
    range.min_depth = k->min_depth;
    range.max_depth = k->max_depth;
    const ImageU8 sel_color = ColorizeDepth(result.depth.view(), range);
    WriteImage((tmp_dir / "depth.png").string(), sel_color.view());
    WriteDepthPly((tmp_dir / "points.ply").string(), result.depth.view(), result.camera,
                  ref.image.view());
    ImageU8 full_color;
    if (!full.depth.empty()) {
      WritePfm((tmp_dir / "depth_full.pfm").string(), full.depth.view());
      full_color = ColorizeDepth(full.depth.view(), range);
      WriteImage((tmp_dir / "depth_full.png").string(), full_color.view());
    } else if (options_.full) {
      full_color = sel_color;
    }
    fs::remove_all(final_dir, ec);
    fs::rename(tmp_dir, final_dir);
    rf.name = ref.name;
    rf.detections = Downscaled(overlay, 640);
    rf.full_depth = Downscaled(full_color, 640);
    if (!options_.full) rf.selective_depth = Downscaled(sel_color, 640);
  } catch (...) {
    fs::remove_all(tmp_dir, ec);
    throw;
  }
  k->timings.Add("write", write_timer.ElapsedMs());
  return rf;
}

std::vector<std::pair<std::string, std::string>> Runner::ReportFacts(
    const KeyFrameSummary& k) const {
  std::vector<std::pair<std::string, std::string>> facts = {
      {"RoIs", std::to_string(k.num_rois)},
      {"RoI area share", Fixed(100 * k.roi_area_share, 1) + " %"},
      {"depth range", Fixed(k.min_depth, 2) + " - " + Fixed(k.max_depth, 2) + " m"},
      {"detection", Fixed(k.timings.Get("detect"), 0) + " ms"},
      {options_.full ? "full depth" : "selective depth", Fixed(k.timings.Get("depth"), 0) + " ms"}};
  if (k.full_depth_ms > 0) {
    facts.push_back(
        {"full depth", Fixed(k.full_depth_ms, 0) + " ms (speed-up " + Fixed(k.speedup, 2) + "x)"});
    facts.push_back({"agreement in RoIs (within 1 plane)", Fixed(100 * k.agreement, 1) + " %"});
  }
  return facts;
}

// The paper's per-key-frame pipeline (Fig. 5): bundle, depth range, detection, selective depth,
// (optionally) the full-image comparison, outputs.
void Runner::ProcessKeyFrame(const BundleIndices& indices, const std::deque<Frame>& window) {
  const Frame& ref = FrameAt(window, indices.reference);
  KeyFrameSummary k;
  k.name = ref.name;
  k.index = ref.index;
  const Bundle bundle = AssembleBundle(indices, window);
  const depth::DepthRange range = DepthRangeOf(ref);
  k.min_depth = range.min_depth;
  k.max_depth = range.max_depth;
  const std::vector<Roi> rois = FindRois(ref, &k);
  const depth::DepthResult result = SelectiveDepth(bundle, rois, range, &k);
  const depth::DepthResult full = CompareWithFull(bundle, result, range, &k);
  ReportFrame rf = WriteKeyFrame(ref, rois, result, full, &k);
  rf.facts = ReportFacts(k);
  report_frames_.push_back(std::move(rf));
  summary_.key_frames.push_back(k);
  if (!job_mode_) WriteSummary();
}

void Runner::CreateRoiSource() {
  if (!options_.full) {
    if (!options_.rois_dir.empty()) {
      roi_source_ = MakeFileRoiSource(options_.rois_dir, options_.score_threshold);
    } else {
      const std::string model =
          options_.model_path.empty() ? DefaultModelPath() : options_.model_path;
      roi_source_ = MakeDetectorRoiSource(model, options_.score_threshold, options_.detect_scale,
                                          ResolveNumThreads(options_.num_threads));
    }
  }
}

void Runner::PrepareJob(std::shared_ptr<RoiSource> roi_source) {
  job_mode_ = true;
  if (options_.full) return;
  if (roi_source) {
    roi_source_ = std::move(roi_source);
  } else {
    CreateRoiSource();
  }
}

KeyFrameSummary Runner::RunKeyFrame(int reference_index) {
  const std::vector<std::string> names = SequenceNames();
  const BundleIndices indices = SelectBundle(static_cast<int>(names.size()), reference_index);
  std::deque<Frame> window;  // in sequence order, as RunPipeline's window
  for (int i = indices.matching[0]; i <= indices.matching[3]; ++i) {
    window.push_back(LoadFrame(i, names[i]));
  }
  EnsureDirectory(options_.out_dir);
  ProcessKeyFrame(indices, window);
  KeyFrameSummary k = std::move(summary_.key_frames.back());
  summary_.key_frames.clear();
  report_frames_.clear();
  return k;
}

// The report rows come back from the key-frame folders: the PNGs are lossless, so the
// downscaled images equal those RunPipeline keeps in memory.
void Runner::WriteRunFiles(const std::vector<KeyFrameSummary>& key_frames, double total_s) {
  summary_ = RunSummary{};
  summary_.key_frames = key_frames;
  summary_.frames_seen = static_cast<int>(SequenceNames().size());
  summary_.total_s = total_s;
  job_total_s_ = total_s;
  report_frames_.clear();
  if (options_.write_report) {
    for (const KeyFrameSummary& k : key_frames) {
      const fs::path dir = fs::path(options_.out_dir) / FrameStem(k.name);
      std::error_code ec;
      auto read_png = [&](const char* file) {
        const fs::path path = dir / file;
        return fs::is_regular_file(path, ec) ? Downscaled(ReadImageRgb(path.string()), 640)
                                             : ImageU8();
      };
      SKYSWEEP_REQUIRE(fs::is_directory(dir, ec))
          << dir.string() << ": key-frame folder missing (run the key-frame first)";
      ReportFrame rf;
      rf.name = k.name;
      rf.detections = read_png("detections.png");
      rf.full_depth = read_png(options_.full ? "depth.png" : "depth_full.png");
      if (!options_.full) rf.selective_depth = read_png("depth.png");
      rf.facts = ReportFacts(k);
      report_frames_.push_back(std::move(rf));
    }
  }
  EnsureDirectory(options_.out_dir);
  WriteSummary();
  WriteReport();
}

RunSummary Runner::Run() {
  CreateRoiSource();
  EnsureDirectory(options_.out_dir);

  std::unique_ptr<FrameFeed> feed;
  long long expected_key_frames = 0;
  KeyFrameScheduler scheduler(options_.key_every);
  switch (options_.follow) {
    case FollowMode::kOff: {
      const std::vector<std::string> names = catalog_.model().ImageNamesInOrder();
      SKYSWEEP_REQUIRE(names.size() >= 5) << options_.sparse_dir << ": " << names.size()
                                          << " images; a five-image bundle needs at least 5";
      for (int k = 2; k + 2 < static_cast<int>(names.size()); ++k) {
        if (scheduler.IsKeyFrame(k)) ++expected_key_frames;
      }
      feed = MakeSequenceFeed(names);
      break;
    }
    case FollowMode::kDirectory:
      feed = MakeDirectoryFeed(options_.images_dir, options_.follow_poll_s,
                               options_.follow_idle_timeout_s);
      break;
    case FollowMode::kStdin:
      feed = MakeStreamFeed(std::cin);
      break;
  }

  ProgressBar progress("key-frames", expected_key_frames);
  std::deque<Frame> window;
  while (!Stopped()) {
    const std::optional<std::string> name = feed->Next(stop_);
    if (!name) break;
    if (options_.follow == FollowMode::kOff) {
      window.push_back(LoadFrame(summary_.frames_seen, *name));
    } else if (auto frame = TryLoadFollowedFrame(summary_.frames_seen, *name)) {
      window.push_back(std::move(*frame));
    } else {
      continue;
    }
    ++summary_.frames_seen;
    if (const auto bundle = scheduler.Push()) {
      ProcessKeyFrame(*bundle, window);
      const KeyFrameSummary& k = summary_.key_frames.back();
      progress.Update(
          static_cast<long long>(summary_.key_frames.size()),
          k.name + ": " + Fixed(k.latency_ms, 0) + " ms, " + std::to_string(k.num_rois) + " RoIs");
    }
    while (!window.empty() && window.front().index < scheduler.FirstNeededFrame()) {
      window.pop_front();
    }
  }
  summary_.interrupted = Stopped();
  progress.Finish(summary_.interrupted ? "interrupted" : "");
  summary_.total_s = total_timer_.ElapsedSeconds();
  WriteSummary();
  WriteReport();
  return summary_;
}

}  // namespace

std::string RunOptions::Validate() const {
  if (sparse_dir.empty()) return "sparse_dir is required";
  if (images_dir.empty()) return "images_dir is required";
  if (out_dir.empty()) return "out_dir is required";
  if (key_every < 1) return "key_every must be >= 1";
  if (!(score_threshold >= 0 && score_threshold < 1)) return "score_threshold must be in [0, 1)";
  if (!(detect_scale >= 0 && detect_scale <= 8)) return "detect_scale must be in [0, 8] (0 = the model's input size)";
  if (std::string e = ValidateFixedDepthRange(min_depth, max_depth); !e.empty()) return e;
  if (full && compare_full) return "full and compare_full exclude each other";
  if (!(follow_idle_timeout_s > 0) || !(follow_poll_s > 0)) {
    return "follow_idle_timeout_s and follow_poll_s must be positive";
  }
  return ValidateDepthOptionsWithoutRange(depth);
}

RunSummary RunPipeline(const RunOptions& options, const std::atomic<bool>* stop) {
  // Before any file is read (the Runner reads the sparse model).
  const std::string error = options.Validate();
  SKYSWEEP_REQUIRE(error.empty()) << error;
  Runner runner(options, stop);
  return runner.Run();
}

namespace {

class JobRunner final : public KeyFrameRunner {
 public:
  JobRunner(const RunOptions& options, std::shared_ptr<RoiSource> roi_source)
      : options_(options), runner_(options_, nullptr) {
    runner_.PrepareJob(std::move(roi_source));
  }
  std::vector<std::string> SequenceNames() const override { return runner_.SequenceNames(); }
  KeyFrameSummary RunKeyFrame(int reference_index) override {
    return runner_.RunKeyFrame(reference_index);
  }
  void WriteRunFiles(const std::vector<KeyFrameSummary>& key_frames, double total_s) override {
    runner_.WriteRunFiles(key_frames, total_s);
  }

 private:
  RunOptions options_;  // the Runner keeps a reference
  Runner runner_;
};

}  // namespace

std::unique_ptr<KeyFrameRunner> MakeKeyFrameRunner(const RunOptions& options,
                                                   std::shared_ptr<RoiSource> roi_source) {
  const std::string error = options.Validate();
  SKYSWEEP_REQUIRE(error.empty()) << error;
  SKYSWEEP_REQUIRE(options.follow == FollowMode::kOff)
      << "key-frame jobs need a fixed sequence (follow off)";
  return std::make_unique<JobRunner>(options, std::move(roi_source));
}

std::string DefaultModelPath() {
  constexpr const char* kName = "building_mobilenetv3.skym";
  if (const char* env = std::getenv("SKYSWEEP_MODEL"); env != nullptr && *env != '\0') return env;
  std::vector<fs::path> candidates;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    candidates.push_back(exe.parent_path() / ".." / "share" / "skysweep" / "models" / kName);
  }
#ifdef SKYSWEEP_SOURCE_MODELS_DIR
  candidates.push_back(fs::path(SKYSWEEP_SOURCE_MODELS_DIR) / kName);
#endif
  for (const auto& c : candidates) {
    if (fs::is_regular_file(c, ec)) return fs::weakly_canonical(c, ec).string();
  }
  return "";
}

}  // namespace skysweep::pipeline
