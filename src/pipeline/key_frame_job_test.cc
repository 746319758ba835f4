// KeyFrameJob: key-frames run one by one, in any order, write the bytes RunPipeline writes, and
// the run files assembled from their summaries hold the same key-frames and report images.
#include "skysweep/pipeline/key_frame_job.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "skysweep/core/error.h"
#include "skysweep/io/roi_json.h"
#include "skysweep/synth/synth.h"
#include "test_roi_files.h"

namespace skysweep::pipeline {
namespace {

namespace fs = std::filesystem;

std::string ReadFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// The images a report embeds (std::regex recurses per character: too deep for base64 images).
// The pictures a report shows and links to (src / href values naming a .jpg or .png file).
std::vector<std::string> PictureRefs(const std::string& html) {
  std::vector<std::string> out;
  for (const std::string attr : {"src=\"", "href=\""}) {
    for (std::size_t pos = html.find(attr); pos != std::string::npos;
         pos = html.find(attr, pos + 1)) {
      const std::size_t begin = pos + attr.size();
      const std::string value = html.substr(begin, html.find('"', begin) - begin);
      if (value.ends_with(".jpg") || value.ends_with(".png")) out.push_back(value);
    }
  }
  return out;
}

class KeyFrameJobTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = fs::temp_directory_path() / ("skysweep_kfjob_" + std::to_string(::getpid()));
    fs::remove_all(root_);
    synth::FlightOptions fo;
    fo.frames = 7;
    fo.width = 200;
    fo.height = 120;
    fo.render.shadows = false;
    fo.render.supersampling = 1;
    const auto frames = pipeline::test_support::WriteTestFlight(fo, 3, root_ / "flight");
    // Ground-truth boxes as RoI files: the selective path.
    pipeline::test_support::WriteGroundTruthRoiFiles(frames, root_ / "rois");
  }
  void TearDown() override { fs::remove_all(root_); }

  RunOptions Options(const std::string& out) const {
    RunOptions o = pipeline::test_support::FlightRunOptions(root_, out);
    o.compare_full = true;
    o.depth.plane_sets[0].num_planes = 64;
    return o;
  }

  fs::path root_;
};

TEST_F(KeyFrameJobTest, AnyOrderGivesTheBytesOfRunPipeline) {
  RunOptions ref = Options("ref");
  ref.num_threads = 2;
  const RunSummary summary = RunPipeline(ref);
  ASSERT_EQ(summary.key_frames.size(), 3u);

  RunOptions o = Options("jobs");
  o.num_threads = 1;  // results do not depend on it
  KeyFrameJob job(o);
  const std::vector<KeyFrameTask> plan = job.Plan();
  ASSERT_EQ(plan.size(), 3u);
  EXPECT_EQ(plan[0].name, "000002.png");
  EXPECT_EQ(plan[0].index, 2);
  EXPECT_EQ(plan[0].out_subdir, "000002");
  EXPECT_EQ(plan[0].views[3], "000004.png");
  std::vector<KeyFrameSummary> done(plan.size());
  for (int i = static_cast<int>(plan.size()) - 1; i >= 0; --i) {
    const KeyFrameSummary k = job.Run(plan[i].index);
    done[i] = KeyFrameSummaryFromJson(KeyFrameSummaryToJson(k));
    EXPECT_EQ(done[i].timings.stages, k.timings.stages);
    EXPECT_EQ(done[i].agreement, k.agreement);
  }
  job.WriteRunFiles(done, 1.5);

  for (const auto& t : plan) {
    const fs::path a = root_ / "ref" / t.out_subdir, b = root_ / "jobs" / t.out_subdir;
    int files = 0;
    for (const auto& entry : fs::directory_iterator(a)) {
      ++files;
      EXPECT_EQ(ReadFile(entry.path()), ReadFile(b / entry.path().filename()))
          << t.out_subdir << "/" << entry.path().filename();
    }
    EXPECT_EQ(files, 10);  // with depth_full.pfm / .png and the three report thumbnails
    EXPECT_EQ(std::distance(fs::directory_iterator(b), fs::directory_iterator{}), files);
  }
  const auto sa = nlohmann::json::parse(ReadFile(root_ / "ref" / "summary.json"));
  const auto sb = nlohmann::json::parse(ReadFile(root_ / "jobs" / "summary.json"));
  ASSERT_EQ(sb["key_frames"].size(), 3u);
  for (int i = 0; i < 3; ++i) {
    for (const char* key : {"name", "index", "num_rois", "roi_area_share", "depth_range",
                            "agreement_within_one_plane"}) {
      EXPECT_EQ(sa["key_frames"][i][key], sb["key_frames"][i][key]) << key;
    }
  }
  EXPECT_EQ(sb["frames_seen"], 7);
  EXPECT_EQ(sb["totals"]["wall_s"], 1.5);
  // Thumbnail and full-size file of full and selective depth, the detections' thumbnail (their
  // full-size overlay is opt-in) per key-frame.
  const auto ua = PictureRefs(ReadFile(root_ / "ref" / "report.html"));
  EXPECT_EQ(ua.size(), 15u);
  EXPECT_EQ(ua, PictureRefs(ReadFile(root_ / "jobs" / "report.html")));
}

TEST_F(KeyFrameJobTest, RejectsBadIndexAndOptions) {
  KeyFrameJob job(Options("x"));
  EXPECT_EQ(job.num_frames(), 7);
  EXPECT_THROW(job.Run(1), InputError);
  EXPECT_THROW(job.Run(5), InputError);
  RunOptions bad = Options("y");
  bad.key_every = 0;
  EXPECT_THROW(KeyFrameJob{bad}, InputError);
  bad = Options("z");
  bad.follow = FollowMode::kStdin;
  EXPECT_THROW(KeyFrameJob{bad}, InputError);
  EXPECT_THROW(KeyFrameSummaryFromJson("{\"name\": 1}"), InputError);
}

}  // namespace
}  // namespace skysweep::pipeline
