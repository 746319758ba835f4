// Key-frames of `skysweep run` as independent jobs: planning, one key-frame per call, the run
// files at the end, and a per-process detector cache so that each worker loads its model once.
#include "skysweep/pipeline/key_frame_job.h"

#include <filesystem>
#include <map>
#include <mutex>
#include <nlohmann/json.hpp>
#include <tuple>

#include "key_frame_runner.h"
#include "roi_source.h"
#include "run_journal.h"
#include "skysweep/core/error.h"
#include "skysweep/core/parallel.h"
#include "skysweep/pipeline/key_frames.h"

namespace skysweep::pipeline {
namespace {

using nlohmann::json;

// Serialises Find() of one shared detector (jobs of several threads may use it).
class SharedRoiSource final : public RoiSource {
 public:
  explicit SharedRoiSource(std::unique_ptr<RoiSource> source) : source_(std::move(source)) {}
  std::vector<Roi> Find(const std::string& name, ImageView<const std::uint8_t> image,
                        int frame_width, int frame_height) override {
    std::lock_guard<std::mutex> lock(mutex_);
    return source_->Find(name, image, frame_width, frame_height);
  }
  std::string Describe() const override { return source_->Describe(); }
  void Prepare(int width, int height, int frame_width, int frame_height) override {
    std::lock_guard<std::mutex> lock(mutex_);
    source_->Prepare(width, height, frame_width, frame_height);
  }
  int NeededLongSide(int stored_width, int stored_height) const override {
    return source_->NeededLongSide(stored_width, stored_height);
  }

 private:
  std::mutex mutex_;
  std::unique_ptr<RoiSource> source_;
};

// The detector RoI source of these options, loaded once per process (null for full / rois_dir,
// which the runner creates itself: cheap).
std::shared_ptr<RoiSource> CachedDetector(const RunOptions& o) {
  if (o.full || !o.rois_dir.empty()) return nullptr;
  const std::string model = o.model_path.empty() ? DefaultModelPath() : o.model_path;
  const int threads = ResolveNumThreads(o.num_threads);
  using Key = std::tuple<std::string, float, double, int>;
  static std::mutex mutex;
  static std::map<Key, std::shared_ptr<RoiSource>> cache;
  std::lock_guard<std::mutex> lock(mutex);
  const Key key{model, o.score_threshold, o.detect_scale, threads};
  auto it = cache.find(key);
  if (it == cache.end()) {
    auto source = std::make_shared<SharedRoiSource>(
        MakeDetectorRoiSource(model, o.score_threshold, o.detect_scale, threads));
    it = cache.emplace(key, std::move(source)).first;
  }
  return it->second;
}

}  // namespace

KeyFrameJob::KeyFrameJob(const RunOptions& options) : options_(options) {
  ThrowIfInvalid(options_.Validate());
  runner_ = MakeKeyFrameRunner(options_, CachedDetector(options_));
}

KeyFrameJob::~KeyFrameJob() = default;

int KeyFrameJob::num_frames() const { return static_cast<int>(runner_->SequenceNames().size()); }

std::vector<KeyFrameTask> KeyFrameJob::Plan() const {
  const std::vector<std::string> names = runner_->SequenceNames();
  SKYSWEEP_REQUIRE(names.size() >= 5) << options_.sparse_dir << ": " << names.size()
                                      << " images; a five-image bundle needs at least 5";
  const KeyFrameScheduler scheduler(options_.key_every);
  std::vector<KeyFrameTask> tasks;
  for (int k = 2; k + 2 < static_cast<int>(names.size()); ++k) {
    if (!scheduler.IsKeyFrame(k)) continue;
    KeyFrameTask t;
    t.name = names[k];
    t.index = k;
    t.views = {names[k - 2], names[k - 1], names[k + 1], names[k + 2]};
    t.out_subdir = std::filesystem::path(names[k]).stem().string();
    tasks.push_back(std::move(t));
  }
  return tasks;
}

KeyFrameSummary KeyFrameJob::Run(int index) {
  const int n = num_frames();
  SKYSWEEP_REQUIRE(index >= 2 && index + 2 < n)
      << "key-frame index " << index << " needs two frames on either side (sequence of " << n
      << " frames)";
  return runner_->RunKeyFrame(index);
}

void KeyFrameJob::WriteRunFiles(const std::vector<KeyFrameSummary>& key_frames, double total_s) {
  runner_->WriteRunFiles(key_frames, total_s);
}

std::string KeyFrameSummaryToJson(const KeyFrameSummary& k) {
  return SummaryToJson(k, true).dump();
}

KeyFrameSummary KeyFrameSummaryFromJson(const std::string& text) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {
    SKYSWEEP_FAIL() << "invalid key-frame summary JSON: " << e.what();
  }
  return SummaryFromJson(j, "key-frame summary");
}

}  // namespace skysweep::pipeline
