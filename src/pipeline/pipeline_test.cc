// End-to-end: a small synthetic flight through RunPipeline with RoIs from files (ground-truth
// building boxes), full-image comparison, outputs, summary and report; plus failure behaviour.
#include "skysweep/pipeline/pipeline.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <nlohmann/json.hpp>

#include "skysweep/core/error.h"
#include "skysweep/io/depth_io.h"
#include "skysweep/io/roi_json.h"
#include "skysweep/synth/synth.h"

namespace skysweep::pipeline {
namespace {

namespace fs = std::filesystem;

class PipelineTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = fs::temp_directory_path() / ("skysweep_pipeline_" + std::to_string(::getpid()));
    fs::remove_all(root_);
    fs::create_directories(root_);
    synth::FlightOptions fo;
    fo.frames = 6;
    fo.width = 480;
    fo.height = 270;
    frames_ = synth::RenderFlight(fo, 7);
    synth::SceneInfo info;
    info.mode = "flight";
    info.seeds = {7};
    synth::WriteSynthFolder(frames_, info, (root_ / "flight").string());
    // RoI files from the ground-truth boxes (what a perfect detector would give).
    fs::create_directories(root_ / "rois");
    for (const auto& f : frames_) {
      RoiList list;
      list.image = f.name;
      list.width = f.image.width();
      list.height = f.image.height();
      for (const auto& b : f.boxes) {
        if (b.ignore) continue;
        Roi r;
        r.x0 = b.x0;
        r.y0 = b.y0;
        r.x1 = b.x1;
        r.y1 = b.y1;
        r.score = 0.9f;
        list.rois.push_back(r);
      }
      WriteRoiJson((root_ / "rois" / (fs::path(f.name).stem().string() + ".json")).string(), list);
    }
    // Depth range from the ground truth of the reference frames.
    std::vector<float> d;
    for (const auto& f : frames_) {
      for (int y = 0; y < f.depth.height(); ++y)
        for (int x = 0; x < f.depth.width(); ++x)
          if (f.depth(x, y) > 0) d.push_back(f.depth(x, y));
    }
    std::sort(d.begin(), d.end());
    min_depth_ = 0.9 * d[d.size() / 100];
    max_depth_ = 1.1 * d[d.size() * 99 / 100];
  }
  static void TearDownTestSuite() { fs::remove_all(root_); }

  RunOptions Options(const std::string& out) const {
    RunOptions o;
    o.sparse_dir = (root_ / "flight" / "sparse").string();
    o.images_dir = (root_ / "flight" / "images").string();
    o.out_dir = (root_ / out).string();
    o.rois_dir = (root_ / "rois").string();
    o.min_depth = min_depth_;
    o.max_depth = max_depth_;
    o.depth.scale = 1.0;
    o.depth.plane_sets[0].num_planes = 48;
    o.num_threads = 2;
    return o;
  }

  static inline fs::path root_;
  static inline std::vector<synth::RenderedFrame> frames_;
  static inline double min_depth_ = 0, max_depth_ = 0;
};

TEST_F(PipelineTest, SelectiveRunWritesEveryKeyFrameAndAgreesWithFull) {
  RunOptions o = Options("out");
  o.compare_full = true;
  const RunSummary s = RunPipeline(o);
  ASSERT_EQ(s.key_frames.size(), 2u);  // frames 2 and 3 of 0..5
  EXPECT_FALSE(s.interrupted);
  for (const auto& k : s.key_frames) {
    const fs::path dir = root_ / "out" / fs::path(k.name).stem();
    for (const char* f : {"rois.json", "detections.png", "depth.pfm", "depth.png", "confidence.pfm",
                          "points.ply", "depth_full.pfm", "depth_full.png"}) {
      EXPECT_TRUE(fs::is_regular_file(dir / f)) << dir / f;
    }
    EXPECT_GT(k.num_rois, 0);
    EXPECT_GT(k.roi_area_share, 0.0);
    EXPECT_LT(k.roi_area_share, 1.0);
    EXPECT_GT(k.full_depth_ms, 0.0);
    // Inside the RoIs the selective result matches the full one (issue 4: >= 95 %).
    std::cout << k.name << ": RoI share " << k.roi_area_share << ", agreement " << k.agreement
              << ", speed-up " << k.speedup << "\n";
    EXPECT_GE(k.agreement, 0.95) << k.name;
    // Outside the RoIs there is no depth.
    const ImageF32 depth = ReadPfm((dir / "depth.pfm").string());
    const RoiList rois = ReadRoiJson((dir / "rois.json").string());
    long long outside_valid = 0;
    for (int y = 0; y < depth.height(); ++y) {
      for (int x = 0; x < depth.width(); ++x) {
        bool inside = false;
        for (const Roi& r : rois.rois) inside |= x >= r.x0 && x < r.x1 && y >= r.y0 && y < r.y1;
        if (!inside && depth(x, y) > 0) ++outside_valid;
      }
    }
    EXPECT_EQ(outside_valid, 0);
  }
  EXPECT_TRUE(fs::is_regular_file(root_ / "out" / "report.html"));
  std::ifstream in(root_ / "out" / "summary.json");
  const auto j = nlohmann::json::parse(in);
  EXPECT_EQ(j["key_frames"].size(), 2u);
  EXPECT_TRUE(j["key_frames"][0]["timings_ms"].contains("depth.sgm"));
}

TEST_F(PipelineTest, DepthRangeFromSparsePoints) {
  RunOptions o = Options("out_points");
  o.min_depth = o.max_depth = 0;  // derive from the synthetic model's points
  o.full = true;
  o.rois_dir.clear();
  const RunSummary s = RunPipeline(o);
  ASSERT_EQ(s.key_frames.size(), 2u);
  for (const auto& k : s.key_frames) {
    // The derived range brackets the true depths of the frame (checked against the GT map).
    const auto& gt = frames_[k.index].depth;
    std::vector<float> d;
    for (int y = 0; y < gt.height(); ++y)
      for (int x = 0; x < gt.width(); ++x)
        if (gt(x, y) > 0) d.push_back(gt(x, y));
    std::sort(d.begin(), d.end());
    EXPECT_LT(k.min_depth, d[d.size() / 20]) << k.name;
    EXPECT_GT(k.max_depth, d[d.size() * 19 / 20]) << k.name;
    EXPECT_GT(k.min_depth, 0.3 * d.front()) << k.name;
  }
}

TEST_F(PipelineTest, KeyEveryAndStopFlag) {
  RunOptions o = Options("out_every");
  o.key_every = 2;
  o.full = true;
  o.rois_dir.clear();
  EXPECT_EQ(RunPipeline(o).key_frames.size(), 1u);  // frame 2 only (4 has no second successor)
  std::atomic<bool> stop{true};
  const RunSummary s = RunPipeline(Options("out_stopped"), &stop);
  EXPECT_TRUE(s.interrupted);
  EXPECT_TRUE(s.key_frames.empty());
  EXPECT_TRUE(fs::is_regular_file(root_ / "out_stopped" / "summary.json"));
}

TEST_F(PipelineTest, BadInputFailsWithoutHalfWrittenFrames) {
  // Copy the flight without one matching image: the run must fail naming it, and leave no
  // key-frame folder that needed it.
  const fs::path broken = root_ / "broken";
  fs::copy(root_ / "flight", broken, fs::copy_options::recursive);
  fs::remove(broken / "images" / "000003.png");
  RunOptions o = Options("out_broken");
  o.sparse_dir = (broken / "sparse").string();
  o.images_dir = (broken / "images").string();
  try {
    RunPipeline(o);
    FAIL() << "missing image accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("000003.png"), std::string::npos) << e.what();
  }
  EXPECT_FALSE(fs::exists(root_ / "out_broken" / "000002"));
  for (const auto& entry : fs::directory_iterator(root_ / "out_broken")) {
    EXPECT_EQ(entry.path().filename().string().find(".tmp"), std::string::npos) << entry.path();
  }
  // Without a fixed range the range comes from the sparse points; a model without points fails.
  const fs::path no_points = root_ / "no_points";
  fs::copy(root_ / "flight", no_points, fs::copy_options::recursive);
  std::ofstream(no_points / "sparse" / "points3D.txt", std::ios::trunc) << "# no points\n";
  RunOptions no_range = Options("out_norange");
  no_range.sparse_dir = (no_points / "sparse").string();
  no_range.min_depth = no_range.max_depth = 0;
  try {
    RunPipeline(no_range);
    FAIL() << "no depth range accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("min_depth and max_depth"), std::string::npos) << e.what();
  }
  RunOptions bad = Options("out_bad");
  bad.key_every = 0;
  EXPECT_THROW(RunPipeline(bad), InputError);
}

}  // namespace
}  // namespace skysweep::pipeline
