// End-to-end selective depth for image sequences (Ruf et al. 2018, Sec. 3 and Fig. 5): key-frame
// scheduling, detection, selective plane-sweep depth, outputs and report. Frames are held in a
// window of at most five (the bundle being completed), so memory does not grow with the sequence;
// a fixed sequence also decodes up to decode_ahead_frames frames ahead on a background thread,
// and finished key-frames are written on another while the next one computes.
#include "skysweep/pipeline/pipeline.h"

#include <unistd.h>
#ifdef __GLIBC__
#include <malloc.h>
#endif

#include <array>
#include <cmath>
#include <cstdint>
#include <deque>
#include <filesystem>
#include <fstream>
#include <future>
#include <iostream>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <set>
#include <sstream>
#include <unordered_map>

#include "background.h"
#include "camera_catalog.h"
#include "fixed_format.h"
#include "frame_feed.h"
#include "frame_input.h"
#include "json_file.h"
#include "key_frame_runner.h"
#include "key_frame_writer.h"
#include "mask_filter.h"
#include "roi_source.h"
#include "roi_tracker.h"
#include "run_journal.h"
#include "skysweep/core/error.h"
#include "skysweep/core/logging.h"
#include "skysweep/core/parallel.h"
#include "skysweep/core/progress.h"
#include "skysweep/core/state_bytes.h"
#include "skysweep/depth/depth_engine.h"
#include "skysweep/io/depth_io.h"
#include "skysweep/io/image_io.h"
#include "skysweep/io/point_cloud.h"
#include "skysweep/io/roi_json.h"
#include "skysweep/io/roi_mask.h"
#include "skysweep/io/sparse_model.h"
#include "skysweep/pipeline/key_frames.h"
#include "skysweep/pipeline/report.h"

namespace skysweep::pipeline {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// The fused change labels per kind (null without a city model).
json ChangeCountsJson(const change::ChangeSummary& s, bool with_model) {
  if (!with_model) return nullptr;
  json j;
  for (change::ChangeLabel l : {change::ChangeLabel::kUnchanged, change::ChangeLabel::kDemolished,
                                change::ChangeLabel::kHeightChanged, change::ChangeLabel::kNew,
                                change::ChangeLabel::kUnobserved})
    j[change::ToString(l)] = s.Count(l);
  return j;
}

// The report's table of the changed buildings, largest |dh| first (demolished and new on top).
ReportTable ChangeTable(const change::ChangeSummary& s) {
  ReportTable t;
  t.title = "Changes against the city model";
  t.note = "unchanged " + std::to_string(s.Count(change::ChangeLabel::kUnchanged)) +
           ", demolished " + std::to_string(s.Count(change::ChangeLabel::kDemolished)) +
           ", height changed " + std::to_string(s.Count(change::ChangeLabel::kHeightChanged)) +
           ", new " + std::to_string(s.Count(change::ChangeLabel::kNew)) + ", unobserved " +
           std::to_string(s.Count(change::ChangeLabel::kUnobserved)) +
           ". Overlay colours: unchanged green, demolished red, raised orange, lowered blue, "
           "new magenta, unobserved grey.";
  t.header = {"building",           "label",       "height change",
              "level of detection", "probability", "key-frames"};
  std::vector<const change::FusedBuilding*> changed;
  for (const change::FusedBuilding& b : s.buildings)
    if (b.label == change::ChangeLabel::kDemolished ||
        b.label == change::ChangeLabel::kHeightChanged)
      changed.push_back(&b);
  std::sort(changed.begin(), changed.end(), [](const auto* a, const auto* b) {
    const bool da = a->label == change::ChangeLabel::kDemolished;
    const bool db = b->label == change::ChangeLabel::kDemolished;
    if (da != db) return da;
    return std::abs(a->dh) > std::abs(b->dh);
  });
  for (const change::FusedNewBuilding& n : s.new_buildings)
    t.rows.push_back({n.id, "new", Fixed(n.height, 1) + " m tall, " + Fixed(n.area_m2, 0) + " m2",
                      "", Fixed(n.probability, 2), std::to_string(n.key_frames.size())});
  for (const auto* b : changed)
    t.rows.push_back({b->id, change::ToString(b->label),
                      b->label == change::ChangeLabel::kDemolished ? "" : Fixed(b->dh, 2) + " m",
                      Fixed(b->lod, 2) + " m", Fixed(b->probability, 2),
                      std::to_string(b->key_frames.size())});
  return t;
}

// The depth colour map (io ColorizeDepth) sampled at n depths from near to far.
std::vector<std::array<std::uint8_t, 3>> DepthColorRamp(int n) {
  ImageF32 ramp(n, 1);
  for (int i = 0; i < n; ++i) ramp(i, 0) = 1.0f + static_cast<float>(i) / (n - 1);
  DepthColorRange range;
  range.min_depth = 1.0;
  range.max_depth = 2.0;
  const ImageU8 colors = ColorizeDepth(ramp.view(), range);
  std::vector<std::array<std::uint8_t, 3>> out(n);
  for (int i = 0; i < n; ++i) out[i] = {colors(i, 0, 0), colors(i, 0, 1), colors(i, 0, 2)};
  return out;
}

// The stages of a key-frame in the order they run, for the report's chart.
std::vector<std::pair<std::string, double>> ChartStages(const KeyFrameSummary& k) {
  std::vector<std::pair<std::string, double>> stages;
  for (const auto& [name, ms] : k.timings.stages) {
    // "depth" is the sum of its "depth.*" stages; "write.*" are the parts of "write".
    if (name != "depth" && name.rfind("write.", 0) != 0) stages.push_back({name, ms});
  }
  if (k.full_depth_ms > 0) stages.push_back({"full depth (comparison)", k.full_depth_ms});
  return stages;
}

// The timing chart's note on a key-frame's RoIs: "detector" or "carried" (a carrying run).
std::string ChartTag(const KeyFrameSummary& k) {
  if (k.rois_from.empty() || k.rois_from == "detector") return "";
  return k.rois_from == "carried" ? "carried" : "detector (" + k.rois_from + ")";
}

// The cameras and depth ranges of the sparse model's images. The model itself is not kept (at
// camera resolution its 2D observations alone are hundreds of MB): each image keeps its camera
// and the depth range of the points it sees (or why there is none). Re-reads the model when an
// unknown frame arrives (online mode: the model grows with the sequence). Thread-safe (the
// decode-ahead thread looks cameras up while the main thread reads depth ranges).

class Runner {
 public:
  Runner(const RunOptions& options, const std::atomic<bool>* stop)
      : options_(options), stop_(stop), catalog_(options.sparse_dir) {}

  // `loading`: the RoI source (MakeRoiSource) loading on another thread since before the sparse
  // model was read; nullptr = created here.
  RunSummary Run(std::future<std::shared_ptr<RoiSource>>* loading = nullptr);
  // Key-frame jobs (key_frame_job.h): one key-frame per call, the run files written on request.
  void PrepareJob(std::shared_ptr<RoiSource> roi_source);
  std::vector<std::string> SequenceNames() const { return catalog_.ImageNamesInOrder(); }
  KeyFrameSummary RunKeyFrame(int reference_index);
  void WriteRunFiles(const std::vector<KeyFrameSummary>& key_frames, double total_s);

 private:
  void CreateRoiSource();
  void LoadCityModel();
  // With a city model: renders it into the key-frame and adds the model-guided RoIs to `job`.
  void AddModelRois(const Frame& ref, const Bundle& bundle, ComputedKeyFrame* job);
  // With a city model: the key-frame's change evidence (before the mask filter, so a building's
  // measured ground counts), fused into fusion_.
  void AnalyseChanges(const Frame& ref, ComputedKeyFrame* job);
  void WriteChanges() const;
  // How frames are read (ReadsReducedFrames) and the engine's scale; after the RoI source exists.
  void ChooseFrameResolution();
  // The RoI source readied (RoiSource::Prepare) for the size the first frame is read at, on a
  // thread of its own while the first frames decode; FindRois waits for it.
  void StartPreparingRoiSource();
  bool Stopped() const { return stop_ != nullptr && stop_->load(); }
  Frame LoadFrame(int index, const std::string& name);
  // Online mode: the frame, or nullopt after reporting why it is skipped.
  std::optional<Frame> TryLoadFollowedFrame(int index, const std::string& name);
  // The next frame of the sequence (decoded ahead or now), nullopt at the end or when stopped.
  std::optional<Frame> NextFrame(FrameFeed* feed);
  // The frame names: a fixed sequence (also listed in *names), a watched folder or stdin.
  std::unique_ptr<FrameFeed> MakeFeed(std::vector<std::string>* names);
  void StartBackgroundThreads(const std::vector<std::string>& names);
  // Whether frames can be read at the depth resolution: depth.scale <= 1/2 and the RoI source
  // (the detector) needs no more pixels than that (judged on the model's first image).
  bool ReadsReducedFrames();
  void ProcessKeyFrame(const BundleIndices& indices, const std::deque<Frame>& window);
  // Writes the key-frame's files, then records it in the summary (on the writer thread when
  // background_writes).
  void FinishKeyFrame(ComputedKeyFrame& job);
  // The steps of ProcessKeyFrame; each fills its part of the key-frame summary `k`.
  depth::DepthRange DepthRangeOf(const Frame& ref);
  std::vector<depth::DepthRange> RoiRangesOf(const Frame& ref, const Camera& camera,
                                             const std::vector<Roi>& rois) const;
  // The key-frame's boxes: the RoI source's, or (tracker_) the carried ones merged with the
  // detector's when the tracker asks for a detection.
  std::vector<Roi> FindRois(const Frame& ref, const depth::DepthRange& range, KeyFrameSummary* k);
  depth::DepthEngine* Engine(const depth::DepthRange& range);
  // rois: stored-frame pixels (mapped to the frame's image here).
  depth::DepthResult SelectiveDepth(const Frame& ref, const Bundle& bundle,
                                    const std::vector<Roi>& rois, const depth::DepthRange& range,
                                    KeyFrameSummary* k);
  depth::DepthResult CompareWithFull(const Bundle& bundle, const depth::DepthResult& selective,
                                     const depth::DepthRange& range, KeyFrameSummary* k);
  void WriteKeyFrame(const ComputedKeyFrame& job, KeyFrameSummary* k) const;
  // --resume: the journal's finished key-frames are taken over (RestoreKeyFrame) instead of
  // computed; the state they carried restores the tracker and the change fusion.
  void OpenJournal();
  void RestoreKeyFrame(const Frame& ref);
  std::string CarriedState() const;
  void RestoreCarriedState(const std::string& bytes);
  // Rewrites summary.json while that costs under a tenth of the time since the last rewrite (its
  // cost grows with the key-frames; a long online run must not slow down). With summary_mutex_.
  void MaybeWriteSummary();
  // The report row of a written key-frame, from the files in its folder (key-frame jobs).
  ReportFrame ReportFrameFromFolder(const KeyFrameSummary& k) const;
  std::vector<std::pair<std::string, std::string>> ReportFacts(const KeyFrameSummary& k) const;
  void WriteSummary() const;  // with summary_mutex_ held
  void WriteReport() const;
  json OptionsJson() const;

  const RunOptions& options_;
  const std::atomic<bool>* stop_;
  CameraCatalog catalog_;
  std::shared_ptr<RoiSource> roi_source_;
  std::unique_ptr<RoiTracker> tracker_;  // detector runs with detect_every > 1 (not in job mode)
  std::unique_ptr<depth::DepthEngine> engine_;
  std::unique_ptr<change::CityModel> city_;       // with options_.city_model
  std::unique_ptr<change::ChangeFusion> fusion_;  // evidence of the key-frames so far
  bool job_mode_ = false;  // PrepareJob: no summary per key-frame, wall time given by the caller
  double job_total_s_ = 0;
  // Frames are read at the depth resolution (ReadsReducedFrames); the engine then applies scale 1.
  bool read_reduced_ = false;
  double engine_scale_ = 1.0;
  std::future<void> roi_source_ready_;  // StartPreparingRoiSource
  mutable std::mutex summary_mutex_;    // guards summary_
  RunSummary summary_;
  std::set<std::string> arrived_;        // online mode: names seen so far (used or skipped)
  std::unique_ptr<OutputLock> lock_;     // a sequence run: one writer per output folder
  std::unique_ptr<RunJournal> journal_;  // a sequence run: what --resume continues from
  std::size_t restored_ = 0;             // key-frames taken over from the journal so far
  int first_decoded_frame_ = 0;          // frames before it are needed by finished key-frames only
  Timer since_summary_;
  double summary_write_ms_ = 0;
  std::unique_ptr<ProgressBar> progress_;
  std::unique_ptr<BackgroundProducer<Frame>> decode_ahead_;
  std::unique_ptr<BackgroundConsumer<ComputedKeyFrame>> writer_;
  double read_ms_ = 0;  // time the main thread spent getting frames since the last key-frame
  Timer total_timer_;
};

Frame Runner::LoadFrame(int index, const std::string& name) {
  const std::optional<CameraCatalog::Entry> entry = catalog_.Find(name);
  SKYSWEEP_REQUIRE(entry.has_value())
      << options_.sparse_dir << ": no camera for image '" << name << "'";
  if (index < first_decoded_frame_) {
    Frame placeholder;
    placeholder.index = index;
    placeholder.name = name;
    return placeholder;
  }
  ScaledFrameImage image =
      ReadFrameImageForScale(options_.images_dir, name, entry->camera, options_.sparse_dir,
                             read_reduced_ ? options_.depth.scale : 1.0);
  Frame f;
  f.index = index;
  f.name = name;
  f.image_id = entry->image_id;
  f.camera = image.camera;
  f.image = std::move(image.image);
  f.stored_width = image.stored_width;
  f.stored_height = image.stored_height;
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
  std::lock_guard<std::mutex> lock(summary_mutex_);
  summary_.skipped_frames.push_back({name, reason});
  return std::nullopt;
}

json Runner::OptionsJson() const {
  json depth_opts = json::parse(depth::ToJsonString(options_.depth));
  return json{{"sparse_dir", options_.sparse_dir},
              {"images_dir", options_.images_dir},
              {"rois", roi_source_ ? roi_source_->Describe() : std::string("none (full image)")},
              {"key_every", options_.key_every},
              {"detect_every", options_.detect_every},
              {"new_view_share", options_.new_view_share},
              {"score_threshold", options_.score_threshold},
              {"detect_scale", options_.detect_scale},
              {"follow", ToString(options_.follow)},
              {"full", options_.full},
              {"compare_full", options_.compare_full},
              {"mask_filter", options_.mask_filter},
              {"fixed_depth_range", {options_.min_depth, options_.max_depth}},
              {"num_threads", ResolveNumThreads(options_.num_threads)},
              {"outputs", options_.outputs.ToString()},
              {"decode_ahead_frames", options_.decode_ahead_frames},
              {"background_writes", options_.background_writes},
              {"simd", depth::ActiveSimdLevel()},
              {"city_model", options_.city_model},
              {"city_transform", options_.city_transform},
              {"change", options_.change},
              {"depth", depth_opts}};
}

namespace {

// `j` as dump(2) does it, every line after the first indented by `indent` more spaces.
void DumpIndented(std::ostream& out, const json& j, int indent) {
  const std::string text = j.dump(2);
  const std::string pad(indent, ' ');
  for (std::size_t start = 0; start < text.size();) {
    const std::size_t end = std::min(text.find('\n', start), text.size());
    if (start > 0) out << '\n' << pad;
    out.write(text.data() + start, static_cast<std::streamsize>(end - start));
    start = end + 1;
  }
}

// A JSON array written element by element, so its size never builds up in memory.
template <typename T, typename F>
void StreamArray(std::ostream& out, const std::vector<T>& items, F&& to_json) {
  if (items.empty()) {
    out << "[]";
    return;
  }
  out << "[\n";
  for (std::size_t i = 0; i < items.size(); ++i) {
    out << "    ";
    DumpIndented(out, to_json(items[i]), 4);
    out << (i + 1 < items.size() ? ",\n" : "\n");
  }
  out << "  ]";
}

}  // namespace

// Streamed: a long run's summary costs no memory beyond its key-frame records.
void Runner::WriteSummary() const {
  double latency = 0, full = 0, share = 0;
  for (const auto& k : summary_.key_frames) {
    latency += k.latency_ms;
    full += k.full_depth_ms;
    share += k.roi_area_share;
  }
  const double n = std::max<std::size_t>(1, summary_.key_frames.size());
  // Keys in name order, as nlohmann::json writes an object; the arrays are streamed.
  const json j{{"changes", ChangeCountsJson(summary_.changes, city_ != nullptr)},
               {"frames_seen", summary_.frames_seen},
               {"interrupted", summary_.interrupted},
               {"key_frames", nullptr},
               {"options", OptionsJson()},
               {"skipped_frames", nullptr},
               {"totals",
                {{"key_frames", summary_.key_frames.size()},
                 {"wall_s", job_mode_ ? job_total_s_ : total_timer_.ElapsedSeconds()},
                 {"mean_latency_ms", latency / n},
                 {"mean_full_depth_ms", full / n},
                 {"mean_roi_area_share", share / n},
                 {"resumed_key_frames", summary_.resumed_key_frames}}}};
  const std::string path = (fs::path(options_.out_dir) / "summary.json").string();
  WriteStreamAtomically(path, [&](std::ostream& out) {
    out << "{\n";
    for (auto it = j.begin(); it != j.end(); ++it) {
      out << "  " << json(it.key()).dump() << ": ";
      if (it.key() == "key_frames") {
        StreamArray(out, summary_.key_frames,
                    [](const KeyFrameSummary& k) { return SummaryToJson(k); });
      } else if (it.key() == "skipped_frames") {
        StreamArray(out, summary_.skipped_frames, [](const SkippedFrame& f) {
          return json{{"name", f.name}, {"reason", f.reason}};
        });
      } else {
        DumpIndented(out, it.value(), 2);
      }
      out << (std::next(it) != j.end() ? ",\n" : "\n");
    }
    out << "}\n";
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
  ro.thumbnail_width = kThumbnailWidth;
  ro.depth_colors = DepthColorRamp(32);
  if (city_) ro.tables.push_back(ChangeTable(summary_.changes));
  // Each key-frame's row from the files in its folder: the same for computed, resumed and
  // key-frame job runs, and nothing held in memory while a long run goes on.
  std::vector<ReportFrame> frames;
  for (const KeyFrameSummary& k : summary_.key_frames) frames.push_back(ReportFrameFromFolder(k));
  const std::string html = RenderHtmlReport(frames, totals, ro);
  const std::string path = (fs::path(options_.out_dir) / "report.html").string();
  WriteBytesAtomically(path, html);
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

// Share of the pixels inside the RoIs (plane_index >= 0 in `selective`) whose depth is within one
// plane step of the full-image sweep (`inverse_step`, 1/m) of the full-image depth. Depths, not
// plane indices, are compared: with per-RoI plane sweeps each RoI has its own planes.
double AgreementInRois(const depth::DepthResult& selective, const depth::DepthResult& full,
                       double inverse_step) {
  long long in_roi = 0, agree = 0;
  for (int y = 0; y < selective.plane_index.height(); ++y) {
    for (int x = 0; x < selective.plane_index.width(); ++x) {
      if (selective.plane_index(x, y) < 0) continue;
      ++in_roi;
      const float zs = selective.depth(x, y), zf = full.depth(x, y);
      if (zs > 0 && zf > 0 && std::abs(1.0 / zs - 1.0 / zf) <= inverse_step) ++agree;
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

// Per-RoI depth ranges from the sparse points the reference sees (per_roi_planes); none when the
// option is off. `camera` and `rois` in the pixels of the frame's image.
std::vector<depth::DepthRange> Runner::RoiRangesOf(const Frame& ref, const Camera& camera,
                                                   const std::vector<Roi>& rois) const {
  if (!options_.depth.per_roi_planes || rois.empty()) return {};
  return catalog_.RoiRangesOf(ref.name, camera, rois);
}

depth::DepthRange Runner::DepthRangeOf(const Frame& ref) {
  if (options_.min_depth > 0) return {options_.min_depth, options_.max_depth};
  return catalog_.DepthRangeOf(ref.name);
}

std::vector<Roi> Runner::FindRois(const Frame& ref, const depth::DepthRange& range,
                                  KeyFrameSummary* k) {
  std::vector<Roi> rois;
  if (roi_source_ && tracker_) {
    // Carried boxes first; the detector only when the tracker asks for it.
    Timer t;
    const Camera stored = ref.camera.Resized(ref.stored_width, ref.stored_height);
    const double mean_depth = std::sqrt(range.min_depth * range.max_depth);
    const std::vector<Roi> carried = tracker_->Predict(stored);
    const DetectReason reason = tracker_->NeedsDetection(stored, mean_depth, carried);
    k->timings.Add("carry", t.ElapsedMs());
    std::vector<Roi> detected;
    if (reason != DetectReason::kNone) {
      Timer d;
      if (roi_source_ready_.valid()) roi_source_ready_.get();  // the rest of its warm-up
      detected = roi_source_->Find(ref.name, ref.image.view(), ref.stored_width, ref.stored_height);
      k->timings.Add("detect", d.ElapsedMs());
      tracker_->DetectorRan(stored);
    }
    rois = tracker_->Merge(detected, carried);
    k->rois_from = ToString(reason);
  } else if (roi_source_) {
    Timer t;
    if (roi_source_ready_.valid()) roi_source_ready_.get();
    rois = roi_source_->Find(ref.name, ref.image.view(), ref.stored_width, ref.stored_height);
    k->timings.Add("detect", t.ElapsedMs());
    k->rois_from = "detector";
  }
  k->num_rois = static_cast<int>(rois.size());
  for (const Roi& r : rois) {
    k->num_carried += r.carried;
    k->building_ids.push_back(r.building_id);
  }
  return rois;
}

// One engine serves the whole sequence (its buffers are sized once); only the depth range
// changes per key-frame.
depth::DepthEngine* Runner::Engine(const depth::DepthRange& range) {
  if (!engine_) {
    depth::DepthOptions o = options_.depth;
    o.scale = engine_scale_;
    o.num_threads = options_.num_threads;
    o.min_depth = range.min_depth;
    o.max_depth = range.max_depth;
    engine_ = depth::DepthEngine::Create(o);
  } else {
    engine_->SetDepthRange(range.min_depth, range.max_depth);
  }
  return engine_.get();
}

depth::DepthResult Runner::SelectiveDepth(const Frame& ref, const Bundle& bundle,
                                          const std::vector<Roi>& rois,
                                          const depth::DepthRange& range, KeyFrameSummary* k) {
  depth::DepthResult result;
  double ms = 0;
  if (options_.full || !rois.empty()) {
    const std::vector<Roi> image_rois = options_.full
                                            ? std::vector<Roi>{}
                                            : RoisResized(rois, ref.stored_width, ref.stored_height,
                                                          ref.image.width(), ref.image.height());
    Timer t;
    if (options_.full) {
      result = Engine(range)->Run(bundle, {});
    } else {
      result = Engine(range)->Run(bundle, image_rois,
                                  RoiRangesOf(ref, bundle.reference.camera, image_rois));
      k->roi_sweeps = result.roi_sweeps;
    }
    ms = t.ElapsedMs();
    for (const auto& [stage, stage_ms] : result.timings.stages) {
      k->timings.Add("depth." + stage, stage_ms);
    }
  } else {
    result = EmptyDepth(bundle.reference.camera, engine_scale_);
  }
  k->roi_area_share = result.roi_area_share;
  k->matched_whole_image = !k->roi_sweeps.empty() && result.matched_whole_image;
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
  const int planes = options_.depth.plane_sets.front().num_planes;
  k->agreement = AgreementInRois(selective, full,
                                 (1.0 / range.min_depth - 1.0 / range.max_depth) / (planes - 1));
  return full;
}

void Runner::WriteKeyFrame(const ComputedKeyFrame& job, KeyFrameSummary* k) const {
  KeyFrameWriteOptions o;
  o.out_dir = options_.out_dir;
  o.outputs = options_.outputs;
  o.thumbnails = options_.write_report;
  WriteKeyFrameFolder(job, o, city_.get(), k);
}

std::vector<std::pair<std::string, std::string>> Runner::ReportFacts(
    const KeyFrameSummary& k) const {
  std::vector<std::pair<std::string, std::string>> facts = {
      {"RoIs", std::to_string(k.num_rois) +
                   (k.num_carried > 0 ? " (" + std::to_string(k.num_carried) + " carried)" : "")},
      {"RoI area share", Fixed(100 * k.roi_area_share, 1) + " %"},
      {"depth range", Fixed(k.min_depth, 2) + " - " + Fixed(k.max_depth, 2) + " m"},
      {"detection", Fixed(k.timings.Get("detect"), 0) + " ms"},
      {options_.full ? "full depth" : "selective depth", Fixed(k.timings.Get("depth"), 0) + " ms"}};
  if (k.full_depth_ms > 0) {
    facts.push_back(
        {"full depth", Fixed(k.full_depth_ms, 0) + " ms (speed-up " + Fixed(k.speedup, 2) + "x)"});
    facts.push_back({"agreement in RoIs (within 1 plane)", Fixed(100 * k.agreement, 1) + " %"});
  }
  if (city_) {
    std::string counts;
    for (const auto& [label, n] : k.change_counts)
      counts += (counts.empty() ? "" : ", ") + label + " " + std::to_string(n);
    facts.push_back({"city model RoIs", std::to_string(k.num_model_rois)});
    facts.push_back({"changes (this key-frame)", counts.empty() ? "none seen" : counts});
    facts.push_back(
        {"change analysis",
         Fixed(k.timings.Get("change.render") + k.timings.Get("change.compare"), 0) + " ms"});
  }
  return facts;
}

void Runner::LoadCityModel() {
  if (options_.city_model.empty()) return;
  Timer t;
  const change::CityTransform transform = options_.city_transform.empty()
                                              ? change::CityTransform{}
                                              : change::ReadCityTransform(options_.city_transform);
  city_ =
      std::make_unique<change::CityModel>(change::ReadCityModel(options_.city_model, transform));
  fusion_ = std::make_unique<change::ChangeFusion>(*city_, options_.change);
  SKYSWEEP_LOG(kInfo) << "city model: " << city_->buildings.size() << " buildings from "
                      << options_.city_model << " in " << Fixed(t.ElapsedMs(), 0) << " ms";
}

void Runner::AddModelRois(const Frame& ref, const Bundle& bundle, ComputedKeyFrame* job) {
  Timer t;
  KeyFrameSummary& k = job->summary;
  job->model_view = change::RenderModel(*city_, bundle.reference.camera.Scaled(engine_scale_),
                                        options_.num_threads);
  if (!options_.full) {
    const std::size_t before = job->rois.size();
    job->rois = change::AddModelGuidedRois(
        job->rois, change::ModelGuidedRois(*city_, *job->model_view, ref.stored_width,
                                           ref.stored_height, options_.change));
    k.num_model_rois = static_cast<int>(job->rois.size() - before);
    k.num_rois = static_cast<int>(job->rois.size());
    k.building_ids.resize(job->rois.size(), 0);
  }
  k.timings.Add("change.render", t.ElapsedMs());
}

void Runner::AnalyseChanges(const Frame& ref, ComputedKeyFrame* job) {
  Timer t;
  change::KeyFrameMeasurement& m = job->measurement;
  m.image = ref.name;
  m.camera = job->result.camera;
  m.depth = job->result.depth.view();
  m.confidence = job->result.confidence.view();
  // The coarsest sweep of the key-frame (per-RoI sweeps differ; the full image has one).
  const int planes = options_.depth.plane_sets.front().num_planes;
  m.inverse_depth_step =
      (1.0 / job->summary.min_depth - 1.0 / job->summary.max_depth) / std::max(1, planes - 1);
  for (const depth::RoiSweep& s : job->result.roi_sweeps)
    m.inverse_depth_step = std::max(m.inverse_depth_step, s.inverse_depth_step);
  m.rois = RoisResized(job->rois, ref.stored_width, ref.stored_height, m.camera.width(),
                       m.camera.height());
  job->change = change::AnalyseKeyFrame(*city_, *job->model_view, m, options_.change);
  m.depth = {};  // the overlay needs only the boxes
  m.confidence = {};
  fusion_->Add(job->change);
  std::map<std::string, int> counts;
  for (const change::BuildingEvidence& e : job->change.buildings) ++counts[ToString(e.label)];
  if (!job->change.new_buildings.empty())
    counts["new"] = static_cast<int>(job->change.new_buildings.size());
  job->summary.change_counts.assign(counts.begin(), counts.end());
  job->summary.timings.Add("change.compare", t.ElapsedMs());
}

void Runner::WriteChanges() const {
  if (!city_) return;
  WriteJsonFile((fs::path(options_.out_dir) / "changes.json").string(),
                change::ChangeSummaryToJson(*city_, summary_.changes, options_.change));
}

// The paper's per-key-frame pipeline (Fig. 5): bundle, depth range, detection, selective depth,
// (optionally) the full-image comparison; then the outputs (in turn or on the writer thread).
void Runner::ProcessKeyFrame(const BundleIndices& indices, const std::deque<Frame>& window) {
  const Frame& ref = FrameAt(window, indices.reference);
  ComputedKeyFrame job;
  KeyFrameSummary& k = job.summary;
  k.name = ref.name;
  k.index = ref.index;
  k.timings.Add("read", read_ms_);
  read_ms_ = 0;
  const Bundle bundle = AssembleBundle(indices, window);
  const depth::DepthRange range = DepthRangeOf(ref);
  k.min_depth = range.min_depth;
  k.max_depth = range.max_depth;
  job.rois = FindRois(ref, range, &k);
  const std::vector<Roi> found = job.rois;  // without the city model's boxes (the tracker's)
  if (city_) AddModelRois(ref, bundle, &job);
  job.result = SelectiveDepth(ref, bundle, job.rois, range, &k);
  job.full = CompareWithFull(bundle, job.result, range, &k);
  for (const Roi& r : job.rois) k.rois_with_outline += !r.outline.empty();
  if (city_) AnalyseChanges(ref, &job);
  if (options_.mask_filter && !options_.full) {
    k.masked_out_pixels =
        FilterDepthByOutlines(job.rois, ref.stored_width, ref.stored_height, &job.result);
  }
  if (tracker_) {
    Timer t;
    tracker_->Update(found, ref.stored_width, ref.stored_height, job.result.depth.view(),
                     job.result.camera);
    k.timings.Add("carry", t.ElapsedMs());
  }
  if (journal_) job.carried_state = CarriedState();
  job.reference = ref;
  if (writer_) {
    writer_->Submit(std::move(job));
  } else {
    FinishKeyFrame(job);
  }
}

void Runner::FinishKeyFrame(ComputedKeyFrame& job) {
  KeyFrameSummary& k = job.summary;
  WriteKeyFrame(job, &k);
  if (journal_) {
    journal_->Record(k, (fs::path(options_.out_dir) / FrameStem(k.name)).string(),
                     job.carried_state);
  }
  std::lock_guard<std::mutex> lock(summary_mutex_);
  summary_.key_frames.push_back(k);
  if (job_mode_) return;
  MaybeWriteSummary();
  progress_->Update(
      static_cast<long long>(summary_.key_frames.size()),
      k.name + ": " + Fixed(k.latency_ms, 0) + " ms, " + std::to_string(k.num_rois) + " RoIs");
}

void Runner::MaybeWriteSummary() {
  if (since_summary_.ElapsedMs() < 10 * summary_write_ms_) return;
  Timer t;
  WriteSummary();
  summary_write_ms_ = t.ElapsedMs();
  since_summary_.Restart();
}

std::string Runner::CarriedState() const {
  if (!tracker_ && !fusion_) return "";  // nothing is carried between key-frames
  StateWriter w;
  w.PutString(tracker_ ? tracker_->SaveState() : std::string());
  w.PutString(fusion_ ? fusion_->SaveState() : std::string());
  return w.Take();
}

void Runner::RestoreCarriedState(const std::string& bytes) {
  if (bytes.empty()) return;
  const std::string source = (fs::path(options_.out_dir) / ".skysweep" / "state").string();
  StateReader r(bytes, source);
  std::string tracker, fusion;
  r.GetString(&tracker);
  r.GetString(&fusion);
  SKYSWEEP_REQUIRE(r.AtEnd()) << source << ": unexpected bytes after the carried state";
  // Both parts are read into copies first: a part that fails leaves neither restored.
  std::optional<RoiTracker> restored_tracker;
  std::optional<change::ChangeFusion> restored_fusion;
  if (tracker_ && !tracker.empty()) restored_tracker.emplace(*tracker_);
  if (restored_tracker) restored_tracker->LoadState(tracker, source);
  if (fusion_ && !fusion.empty()) restored_fusion.emplace(*fusion_);
  if (restored_fusion) restored_fusion->LoadState(fusion, source);
  if (restored_tracker) *tracker_ = std::move(*restored_tracker);
  if (restored_fusion)
    fusion_ = std::make_unique<change::ChangeFusion>(std::move(*restored_fusion));
}

void Runner::OpenJournal() {
  lock_ = std::make_unique<OutputLock>(options_.out_dir);
  RemoveLeftoverTemporaries(options_.out_dir);
  journal_ = std::make_unique<RunJournal>(options_.out_dir, OptionsJson(), options_.resume);
  const std::vector<RunJournal::Entry>& done = journal_->completed();
  if (done.empty()) return;
  try {
    RestoreCarriedState(journal_->LastState());
  } catch (const InputError& e) {
    // The state matched its size and CRC-32 but does not fit this run (a city model file
    // rewritten under the same name): nothing finished can be continued.
    SKYSWEEP_LOG(kWarning) << e.what() << "; computing every key-frame again";
    journal_->Restart();
    return;
  }
  // The next key-frame's bundle starts two frames before its reference.
  if (options_.follow == FollowMode::kOff) {
    first_decoded_frame_ = done.back().summary.index + options_.key_every - 2;
  }
  SKYSWEEP_LOG(kInfo) << options_.out_dir << ": resuming after " << done.size()
                      << " finished key-frames (the last " << done.back().summary.name << ")";
}

void Runner::RestoreKeyFrame(const Frame& ref) {
  const KeyFrameSummary& k = journal_->completed()[restored_].summary;
  SKYSWEEP_REQUIRE(k.name == ref.name && k.index == ref.index)
      << options_.out_dir << ": cannot resume: key-frame " << restored_ + 1
      << " of the interrupted run is " << k.name << " (frame " << k.index << "), of this sequence "
      << ref.name << " (frame " << ref.index << "); the sequence changed";
  ++restored_;
  std::lock_guard<std::mutex> lock(summary_mutex_);
  summary_.key_frames.push_back(k);
  ++summary_.resumed_key_frames;
  progress_->Update(static_cast<long long>(summary_.key_frames.size()),
                    k.name + ": finished before");
}

std::optional<Frame> Runner::NextFrame(FrameFeed* feed) {
  Timer t;
  std::optional<Frame> frame;
  const int index = summary_.frames_seen;  // only this thread changes it
  if (decode_ahead_) {
    frame = decode_ahead_->Next();
  } else {
    while (!Stopped()) {
      const std::optional<std::string> name = feed->Next(stop_);
      if (!name) break;
      if (options_.follow == FollowMode::kOff) {
        frame = LoadFrame(index, *name);
      } else {
        frame = TryLoadFollowedFrame(index, *name);
      }
      if (frame) break;
    }
  }
  read_ms_ += t.ElapsedMs();
  return frame;
}

// The decode-ahead of a fixed sequence and the writer thread, as the options ask.
void Runner::StartBackgroundThreads(const std::vector<std::string>& names) {
  if (options_.follow == FollowMode::kOff && options_.decode_ahead_frames > 0) {
    auto next = std::make_shared<std::size_t>(0);
    decode_ahead_ = std::make_unique<BackgroundProducer<Frame>>(
        options_.decode_ahead_frames, [this, names, next]() -> std::optional<Frame> {
          if (*next >= names.size() || Stopped()) return std::nullopt;
          const std::size_t i = (*next)++;
          return LoadFrame(static_cast<int>(i), names[i]);
        });
  }
  if (options_.background_writes) {
    writer_ = std::make_unique<BackgroundConsumer<ComputedKeyFrame>>(
        1, [this](ComputedKeyFrame& job) { FinishKeyFrame(job); });
  }
}

bool Runner::ReadsReducedFrames() {
  if (!ReadsFramesReduced(options_.depth.scale)) return false;
  if (!roi_source_) return true;
  const std::vector<std::string> names = catalog_.ImageNamesInOrder();
  if (names.empty()) return roi_source_->NeededLongSide(0, 0) == 0;
  const Camera camera = catalog_.Find(names.front())->camera;
  const int reduced = std::max(DepthScaledSize(camera.width(), options_.depth.scale),
                               DepthScaledSize(camera.height(), options_.depth.scale));
  return reduced >= roi_source_->NeededLongSide(camera.width(), camera.height());
}

// The RoI source of a run's options: none (--full), RoI files, or the detector.
std::shared_ptr<RoiSource> MakeRoiSource(const RunOptions& options) {
  if (options.full) return nullptr;
  if (!options.rois_dir.empty())
    return MakeFileRoiSource(options.rois_dir, options.score_threshold);
  const std::string model = options.model_path.empty() ? DefaultModelPath() : options.model_path;
  return MakeDetectorRoiSource(model, options.score_threshold, options.detect_scale,
                               ResolveNumThreads(options.num_threads));
}

void Runner::CreateRoiSource() { roi_source_ = MakeRoiSource(options_); }

void Runner::StartPreparingRoiSource() {
  if (!roi_source_) return;
  const std::vector<std::string> names = catalog_.ImageNamesInOrder();
  if (names.empty()) return;  // online mode without a model yet: the first Find pays
  const Camera camera = catalog_.Find(names.front())->camera;
  const int sw = camera.width(), sh = camera.height();
  const double scale = read_reduced_ ? options_.depth.scale : 1.0;
  const int w = read_reduced_ ? DepthScaledSize(sw, scale) : sw;
  const int h = read_reduced_ ? DepthScaledSize(sh, scale) : sh;
  RoiSource* source = roi_source_.get();
  roi_source_ready_ =
      std::async(std::launch::async, [source, w, h, sw, sh] { source->Prepare(w, h, sw, sh); });
}

void Runner::ChooseFrameResolution() {
  read_reduced_ = ReadsReducedFrames();
  engine_scale_ = read_reduced_ ? 1.0 : options_.depth.scale;
}

void Runner::PrepareJob(std::shared_ptr<RoiSource> roi_source) {
  job_mode_ = true;
  if (!options_.full) {
    if (roi_source) {
      roi_source_ = std::move(roi_source);
    } else {
      CreateRoiSource();
    }
  }
  ChooseFrameResolution();
  LoadCityModel();
}

// RunPipeline's steps for one key-frame: the five frames read as its window holds them, the
// outputs written in turn (no writer thread), nothing kept afterwards.
KeyFrameSummary Runner::RunKeyFrame(int reference_index) {
  const std::vector<std::string> names = SequenceNames();
  const BundleIndices indices = SelectBundle(static_cast<int>(names.size()), reference_index);
  std::deque<Frame> window;  // in sequence order, as RunPipeline's window
  for (int i = indices.matching[0]; i <= indices.matching[3]; ++i) {
    window.push_back(LoadFrame(i, names[i]));
  }
  EnsureDirectory(options_.out_dir);
  ProcessKeyFrame(indices, window);
  std::lock_guard<std::mutex> lock(summary_mutex_);
  KeyFrameSummary k = std::move(summary_.key_frames.back());
  summary_.key_frames.clear();
  return k;
}

ReportFrame Runner::ReportFrameFromFolder(const KeyFrameSummary& k) const {
  const std::string stem = FrameStem(k.name);
  const fs::path dir = fs::path(options_.out_dir) / stem;
  std::error_code ec;
  SKYSWEEP_REQUIRE(fs::is_directory(dir, ec))
      << dir.string() << ": key-frame folder missing (run the key-frame first)";
  // As WriteKeyFrame records them: a path for each file that was written.
  auto picture = [&](const char* file, const char* thumb) {
    ReportImage ri;
    if (fs::is_regular_file(dir / file, ec)) ri.full_size = stem + "/" + file;
    if (options_.write_report && fs::is_regular_file(dir / thumb, ec)) {
      ri.thumbnail = stem + "/" + thumb;
    }
    return ri;
  };
  ReportFrame rf;
  rf.name = k.name;
  rf.min_depth = k.min_depth;
  rf.max_depth = k.max_depth;
  rf.detections = picture("detections.png", "thumb_detections.jpg");
  (options_.full ? rf.full_depth : rf.selective_depth) = picture("depth.png", "thumb_depth.jpg");
  if (!options_.full) rf.full_depth = picture("depth_full.png", "thumb_depth_full.jpg");
  if (city_) rf.change = picture("change.png", "thumb_change.jpg");
  rf.facts = ReportFacts(k);
  rf.stage_ms = ChartStages(k);
  rf.chart_tag = ChartTag(k);
  return rf;
}

void Runner::WriteRunFiles(const std::vector<KeyFrameSummary>& key_frames, double total_s) {
  std::lock_guard<std::mutex> lock(summary_mutex_);
  summary_ = RunSummary{};
  summary_.key_frames = key_frames;
  summary_.frames_seen = static_cast<int>(SequenceNames().size());
  summary_.total_s = total_s;
  job_total_s_ = total_s;
  EnsureDirectory(options_.out_dir);
  WriteSummary();
  WriteReport();
}

std::unique_ptr<FrameFeed> Runner::MakeFeed(std::vector<std::string>* names) {
  switch (options_.follow) {
    case FollowMode::kOff:
      *names = catalog_.ImageNamesInOrder();
      SKYSWEEP_REQUIRE(names->size() >= 5) << options_.sparse_dir << ": " << names->size()
                                           << " images; a five-image bundle needs at least 5";
      return MakeSequenceFeed(*names);
    case FollowMode::kDirectory:
      return MakeDirectoryFeed(
          options_.images_dir,
          {.poll_s = options_.follow_poll_s,
           .idle_timeout_s = options_.follow_idle_timeout_s,
           .max_backlog = options_.follow_max_backlog,
           .on_skip = [this](const std::string& name, const std::string& reason) {
             SKYSWEEP_LOG(kWarning) << "skipping frame " << name << ": " << reason;
             std::lock_guard<std::mutex> lock(summary_mutex_);
             summary_.skipped_frames.push_back({name, reason});
           }});
    case FollowMode::kStdin:
      return MakeStreamFeed(std::cin);
  }
  return nullptr;
}

RunSummary Runner::Run(std::future<std::shared_ptr<RoiSource>>* loading) {
  if (loading != nullptr) {
    roi_source_ = loading->get();
  } else {
    CreateRoiSource();
  }
  // A sequence run carries RoIs between the detector's key-frames (key-frame jobs run in any
  // order and detect on each).
  if (roi_source_ && options_.rois_dir.empty() && options_.detect_every > 1) {
    RoiTrackerOptions t;
    t.detect_every = options_.detect_every;
    t.new_view_share = options_.new_view_share;
    tracker_ = std::make_unique<RoiTracker>(t);
  }
  ChooseFrameResolution();
  StartPreparingRoiSource();
  LoadCityModel();
  EnsureDirectory(options_.out_dir);
  OpenJournal();

  std::vector<std::string> names;  // a fixed sequence's, for the decode-ahead
  const std::unique_ptr<FrameFeed> feed = MakeFeed(&names);
  KeyFrameScheduler scheduler(options_.key_every);
  long long expected_key_frames = 0;
  for (int k = 2; k + 2 < static_cast<int>(names.size()); ++k) {
    expected_key_frames += scheduler.IsKeyFrame(k);
  }
  progress_ = std::make_unique<ProgressBar>("key-frames", expected_key_frames);
  StartBackgroundThreads(names);
  std::deque<Frame> window;
  while (!Stopped()) {
    std::optional<Frame> frame = NextFrame(feed.get());
    if (!frame) break;
    window.push_back(std::move(*frame));
    {
      std::lock_guard<std::mutex> lock(summary_mutex_);
      ++summary_.frames_seen;
    }
    if (const auto bundle = scheduler.Push()) {
      if (restored_ < journal_->completed().size()) {
        RestoreKeyFrame(FrameAt(window, bundle->reference));
      } else {
        ProcessKeyFrame(*bundle, window);
      }
    }
    while (!window.empty() && window.front().index < scheduler.FirstNeededFrame()) {
      window.pop_front();
    }
  }
  decode_ahead_.reset();
  if (writer_) writer_->Finish();  // every computed key-frame is written, also after a stop
  std::lock_guard<std::mutex> lock(summary_mutex_);
  summary_.interrupted = Stopped();
  progress_->Finish(summary_.interrupted ? "interrupted" : "");
  summary_.total_s = total_timer_.ElapsedSeconds();
  if (fusion_) summary_.changes = fusion_->Result();
  WriteChanges();
  WriteSummary();
  WriteReport();
  return summary_;
}

}  // namespace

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
  ThrowIfInvalid(options.Validate());
  SKYSWEEP_REQUIRE_FIELD(options.follow == FollowMode::kOff, "follow")
      << "must be off for key-frame jobs (a fixed sequence)";
  return std::make_unique<JobRunner>(options.Resolved(), std::move(roi_source));
}

RunSummary RunPipeline(const RunOptions& given, const std::atomic<bool>* stop) {
  // Before any file is read (the Runner reads the sparse model).
  ThrowIfInvalid(given.Validate());
  const RunOptions options = given.Resolved();
  // The detector (LibTorch and the model: about half a second) loads while the sparse model is
  // read.
  std::future<std::shared_ptr<RoiSource>> loading =
      std::async(std::launch::async, [&options] { return MakeRoiSource(options); });
  Runner runner(options, stop);
  return runner.Run(&loading);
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
