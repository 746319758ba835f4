// End-to-end: a small synthetic flight through RunPipeline with RoIs from files (ground-truth
// building boxes), full-image comparison, outputs, summary and report; plus failure behaviour.
#include "skysweep/pipeline/pipeline.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "skysweep/core/error.h"
#include "skysweep/io/depth_io.h"
#include "skysweep/io/roi_json.h"
#include "skysweep/io/roi_mask.h"
#include "skysweep/synth/synth.h"
#include "test_roi_files.h"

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
    frames_ = pipeline::test_support::WriteTestFlight(fo, 7, root_ / "flight");
    // RoI files from the ground-truth boxes (what a perfect detector would give).
    pipeline::test_support::WriteGroundTruthRoiFiles(frames_, root_ / "rois", 0.9f);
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
    RunOptions o = pipeline::test_support::FlightRunOptions(root_, out);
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

// Building outlines on the boxes (here the exact instance masks): depth survives on the outlines
// only, mask.png labels them, and without the filter the same run keeps every pixel.
TEST_F(PipelineTest, MaskFilterKeepsDepthOnTheBuildingOutlines) {
  pipeline::test_support::WriteGroundTruthRoiFiles(frames_, root_ / "rois_outlined", 0.9f, true);
  RunOptions o = Options("masked");
  o.rois_dir = (root_ / "rois_outlined").string();
  o.write_report = false;
  const RunSummary masked = RunPipeline(o);
  o.out_dir = (root_ / "unmasked").string();
  o.mask_filter = false;
  const RunSummary unmasked = RunPipeline(o);
  ASSERT_EQ(masked.key_frames.size(), 2u);
  for (std::size_t i = 0; i < masked.key_frames.size(); ++i) {
    const KeyFrameSummary& k = masked.key_frames[i];
    const fs::path stem = fs::path(k.name).stem();
    const RoiList list = ReadRoiJson((root_ / "masked" / stem / "rois.json").string());
    ASSERT_FALSE(list.rois.empty());
    EXPECT_EQ(k.rois_with_outline, static_cast<int>(list.rois.size()));
    for (const Roi& r : list.rois) EXPECT_FALSE(r.outline.empty());
    const cv::Mat labels =
        cv::imread((root_ / "masked" / stem / "mask.png").string(), cv::IMREAD_UNCHANGED);
    ASSERT_EQ(labels.type(), CV_16UC1);
    const ImageU16 expected = RasterizeOutlines(list.rois, list.width, list.height);
    const ImageF32 with = ReadPfm((root_ / "masked" / stem / "depth.pfm").string());
    const ImageF32 without = ReadPfm((root_ / "unmasked" / stem / "depth.pfm").string());
    // The unfiltered run still labels the masks.
    EXPECT_TRUE(fs::exists(root_ / "unmasked" / stem / "mask.png"));
    std::vector<PixelRect> boxes;
    for (const Roi& r : list.rois) boxes.push_back(r.CoveredPixels(with.width(), with.height()));
    const auto in_a_box = [&](int x, int y) {
      for (const PixelRect& p : boxes)
        if (p.x0 <= x && x < p.x1 && p.y0 <= y && y < p.y1) return true;
      return false;
    };
    const synth::RenderedFrame& f = frames_[k.index];
    long long building = 0, building_kept = 0, other = 0, other_kept = 0, removed = 0;
    for (int y = 0; y < with.height(); ++y) {
      for (int x = 0; x < with.width(); ++x) {
        ASSERT_EQ(labels.at<std::uint16_t>(y, x), expected(x, y));
        if (with(x, y) > 0) {
          EXPECT_EQ(with(x, y), without(x, y));
        }
        removed += without(x, y) > 0 && with(x, y) == 0;
        if (!in_a_box(x, y) || without(x, y) <= 0) continue;
        if (f.instance_mask(x, y) != 0) {
          ++building;
          building_kept += with(x, y) > 0;
        } else {
          ++other;
          other_kept += with(x, y) > 0;
        }
      }
    }
    EXPECT_EQ(removed, k.masked_out_pixels);
    EXPECT_EQ(unmasked.key_frames[i].masked_out_pixels, 0);
    ASSERT_GT(building, 0);
    ASSERT_GT(other, 0);
    // Building pixels of neighbouring boxes' buildings count as building too (they are kept
    // when their own box's outline holds them).
    EXPECT_GT(static_cast<double>(building_kept) / building, 0.95);
    EXPECT_EQ(other_kept, 0);
  }
}

TEST_F(PipelineTest, SelectiveRunWritesEveryKeyFrameAndAgreesWithFull) {
  RunOptions o = Options("out");
  o.compare_full = true;
  const RunSummary s = RunPipeline(o);
  ASSERT_EQ(s.key_frames.size(), 2u);  // frames 2 and 3 of 0..5
  EXPECT_FALSE(s.interrupted);
  for (const auto& k : s.key_frames) {
    const fs::path dir = root_ / "out" / fs::path(k.name).stem();
    for (const char* f : {"rois.json", "thumb_detections.jpg", "depth.pfm", "depth.png",
                          "confidence.pfm", "points.ply", "depth_full.pfm", "depth_full.png"}) {
      EXPECT_TRUE(fs::is_regular_file(dir / f)) << dir / f;
    }
    EXPECT_GT(k.num_rois, 0);
    EXPECT_GT(k.roi_area_share, 0.0);
    EXPECT_LT(k.roi_area_share, 1.0);
    EXPECT_GT(k.full_depth_ms, 0.0);
    // Inside the RoIs the selective result matches the full one (>= 95 %).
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
  // Per-RoI sweeps: one entry per RoI with its range, planes and step.
  const auto& sweeps = j["key_frames"][0]["roi_sweeps"];
  ASSERT_EQ(static_cast<int>(sweeps.size()), s.key_frames[0].num_rois);
  EXPECT_EQ(sweeps[0]["num_planes"], 48);
  EXPECT_GT(sweeps[0]["inverse_depth_step"].get<double>(), 0.0);
  EXPECT_GT(sweeps[0]["range"][1].get<double>(), sweeps[0]["range"][0].get<double>());
  // rois.json carries the same sweep per box (and still reads as a RoI list).
  const std::string first = j["key_frames"][0]["name"].get<std::string>();
  std::ifstream rois_in(root_ / "out" / fs::path(first).stem() / "rois.json");
  const auto rois = nlohmann::json::parse(rois_in);
  ASSERT_EQ(rois["rois"].size(), sweeps.size());
  for (std::size_t i = 0; i < sweeps.size(); ++i) {
    EXPECT_EQ(rois["rois"][i]["depth_sweep"], sweeps[i]) << i;
  }
}

std::map<std::string, std::string> KeyFrameFiles(const fs::path& out) {
  std::map<std::string, std::string> files;
  for (const auto& entry : fs::recursive_directory_iterator(out)) {
    // Not summary.json and report.html, nor the run's record for --resume (.skysweep/).
    if (!entry.is_regular_file() || entry.path().parent_path() == out ||
        fs::relative(entry.path(), out).string().rfind(".skysweep", 0) == 0) {
      continue;
    }
    std::ifstream in(entry.path(), std::ios::binary);
    std::ostringstream bytes;
    bytes << in.rdbuf();
    files[fs::relative(entry.path(), out).string()] = bytes.str();
  }
  return files;
}

// Decoding ahead and writing in the background change when work happens, never what is written.
// At depth scale 1/2 the frames are read at the depth resolution (the reduced-read path).
TEST_F(PipelineTest, BackgroundDecodeAndWritesAreByteIdenticalToTheSerialPath) {
  RunOptions serial = Options("out_serial");
  serial.depth.scale = 0.5;
  serial.compare_full = true;
  // The selective map sweeps the full map's planes here, so the two must agree inside the RoIs
  // (with per-RoI planes the selective sweep is finer than the full one and they agree less:
  // 0.94 on this scene; its accuracy is measured against ground truth by depth_accuracy_eval).
  serial.depth.per_roi_planes = false;
  serial.decode_ahead_frames = 0;
  serial.background_writes = false;
  RunOptions overlapped = serial;
  overlapped.out_dir = (root_ / "out_overlapped").string();
  overlapped.decode_ahead_frames = 3;
  overlapped.background_writes = true;
  const RunSummary a = RunPipeline(serial);
  const RunSummary b = RunPipeline(overlapped);
  ASSERT_EQ(a.key_frames.size(), 2u);
  ASSERT_EQ(b.key_frames.size(), 2u);
  const auto files_a = KeyFrameFiles(root_ / "out_serial");
  const auto files_b = KeyFrameFiles(root_ / "out_overlapped");
  EXPECT_EQ(files_a.size(), 2u * 10);  // 6 outputs, 3 thumbnails and rois.json per key-frame
  ASSERT_EQ(files_a.size(), files_b.size());
  for (const auto& [name, bytes] : files_a) {
    ASSERT_TRUE(files_b.count(name)) << name;
    EXPECT_TRUE(files_b.at(name) == bytes) << name << " differs";
  }
  // Depth at half the stored size; RoIs stay in stored-frame pixels.
  const fs::path dir = root_ / "out_overlapped" / fs::path(b.key_frames[0].name).stem();
  const ImageF32 depth = ReadPfm((dir / "depth.pfm").string());
  EXPECT_EQ(depth.width(), 240);
  EXPECT_EQ(depth.height(), 135);
  EXPECT_EQ(ReadRoiJson((dir / "rois.json").string()).width, 480);
  for (const auto& k : b.key_frames) EXPECT_GE(k.agreement, 0.95) << k.name;
}

// A stop while key-frames are computed and written in the background: every key-frame that
// summary.json lists is complete on disk, and no temporary folder is left.
TEST_F(PipelineTest, StopDuringARunLeavesEveryListedKeyFrameComplete) {
  RunOptions o = Options("out_stop_mid");
  std::atomic<bool> stop{false};
  std::thread stopper([&] {
    const fs::path summary = root_ / "out_stop_mid" / "summary.json";
    for (int i = 0; i < 2000 && !fs::exists(summary); ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    stop = true;
  });
  const RunSummary s = RunPipeline(o, &stop);
  stopper.join();
  std::ifstream in(root_ / "out_stop_mid" / "summary.json");
  const auto j = nlohmann::json::parse(in);
  EXPECT_EQ(j["key_frames"].size(), s.key_frames.size());
  for (const auto& k : j["key_frames"]) {
    const fs::path dir = root_ / "out_stop_mid" / fs::path(k["name"].get<std::string>()).stem();
    for (const char* f : {"rois.json", "thumb_detections.jpg", "depth.pfm", "depth.png",
                          "confidence.pfm", "points.ply", "thumb_depth.jpg"}) {
      EXPECT_TRUE(fs::is_regular_file(dir / f)) << dir / f;
    }
  }
  for (const auto& entry : fs::directory_iterator(root_ / "out_stop_mid")) {
    if (entry.path().filename() == ".skysweep") continue;  // the record --resume continues from
    EXPECT_EQ(entry.path().filename().string().rfind(".", 0), std::string::npos)
        << "left over: " << entry.path();
  }
  EXPECT_TRUE(fs::is_regular_file(root_ / "out_stop_mid" / "report.html"));
}

TEST_F(PipelineTest, OutputsChooseTheFilesPerKeyFrame) {
  KeyFrameOutputs outputs;
  EXPECT_EQ(outputs.ToString(), "depth,confidence,ply,png");  // the full-size overlay is opt-in
  EXPECT_TRUE(KeyFrameOutputs::FromString("all", &outputs).empty());
  EXPECT_EQ(outputs.ToString(), "depth,confidence,ply,png,overlay");
  EXPECT_TRUE(KeyFrameOutputs::FromString("ply,depth", &outputs).empty());
  EXPECT_EQ(outputs.ToString(), "depth,ply");
  const FieldError unknown = KeyFrameOutputs::FromString("depth,pngs", &outputs);
  EXPECT_EQ(unknown.field, "outputs");
  EXPECT_THAT(unknown.detail, ::testing::HasSubstr("'pngs'"));
  EXPECT_THAT(KeyFrameOutputs::FromString("", &outputs).detail, ::testing::HasSubstr("empty"));
  EXPECT_EQ(outputs.ToString(), "depth,ply");  // unchanged by the failed parses
  RunOptions o = Options("out_some");
  o.outputs = outputs;
  o.write_report = false;
  const RunSummary s = RunPipeline(o);
  ASSERT_EQ(s.key_frames.size(), 2u);
  std::set<std::string> names;
  for (const auto& entry : fs::directory_iterator(root_ / "out_some" / "000002")) {
    names.insert(entry.path().filename().string());
  }
  EXPECT_EQ(names, (std::set<std::string>{"depth.pfm", "points.ply", "rois.json"}));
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
    EXPECT_EQ(e.field(), "min_depth") << e.what();
    EXPECT_NE(std::string(e.detail()).find("must be given (and the maximum)"), std::string::npos)
        << e.what();
  }
  RunOptions bad = Options("out_bad");
  bad.key_every = 0;
  try {
    RunPipeline(bad);
    ADD_FAILURE() << "key_every 0 accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "key_every");
  }
}

std::string FileBytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

// Runs with names from "standard input" (a string stream in place of std::cin).
RunSummary RunWithStdin(const RunOptions& o, const std::vector<std::string>& names) {
  std::stringstream in;
  for (const auto& n : names) in << n << '\n';
  std::streambuf* saved = std::cin.rdbuf(in.rdbuf());
  try {
    RunSummary s = RunPipeline(o);
    std::cin.rdbuf(saved);
    return s;
  } catch (...) {
    std::cin.rdbuf(saved);
    throw;
  }
}

// Online mode under faults: frames that arrive truncated, twice, deleted or as something that
// is not an image are each reported once and skipped, the run goes on, and the key-frames of the
// good frames are byte-identical to those of a clean run over the same frames.
TEST_F(PipelineTest, FollowModeReportsAndSkipsFaultyFrames) {
  synth::FlightOptions fo;
  fo.frames = 9;
  fo.width = 480;
  fo.height = 270;
  const fs::path flight = root_ / "follow_flight";
  const auto frames = pipeline::test_support::WriteTestFlight(fo, 11, flight);
  std::vector<std::string> names;
  for (const auto& f : frames) names.push_back(f.name);
  const fs::path images = flight / "images";
  const std::string png = FileBytes(images / names[2]);
  std::ofstream(images / names[2], std::ios::binary | std::ios::trunc)
      << png.substr(0, png.size() / 2);
  std::ofstream(images / names[4], std::ios::trunc) << "not an image\n";
  fs::remove(images / names[5]);

  RunOptions o = Options("out_follow_clean");
  o.sparse_dir = (flight / "sparse").string();
  o.images_dir = images.string();
  o.full = true;
  o.rois_dir.clear();
  o.write_report = false;
  o.follow = FollowMode::kStdin;
  const std::vector<std::string> good = {names[0], names[1], names[3],
                                         names[6], names[7], names[8]};
  const RunSummary clean = RunWithStdin(o, good);
  ASSERT_EQ(clean.key_frames.size(), 2u);
  EXPECT_TRUE(clean.skipped_frames.empty());

  std::vector<std::string> faulty = names;
  faulty.insert(faulty.begin() + 4, names[3]);  // 000003 arrives twice
  o.out_dir = (root_ / "out_follow_stdin").string();
  const RunSummary stdin_run = RunWithStdin(o, faulty);
  o.follow = FollowMode::kDirectory;
  o.follow_poll_s = 0.01;
  o.follow_idle_timeout_s = 0.3;
  o.out_dir = (root_ / "out_follow_dir").string();
  const RunSummary dir_run = RunPipeline(o);

  const auto reasons = [](const RunSummary& s) {
    std::vector<std::string> r;
    for (const auto& f : s.skipped_frames) r.push_back(f.name + " | " + f.reason);
    return r;
  };
  using ::testing::AllOf;
  using ::testing::ElementsAre;
  using ::testing::HasSubstr;
  using ::testing::StartsWith;
  EXPECT_THAT(reasons(stdin_run),
              ElementsAre(AllOf(StartsWith(names[2] + " | "), HasSubstr("truncated PNG")),
                          AllOf(StartsWith(names[3] + " | "), HasSubstr("arrived again")),
                          AllOf(StartsWith(names[4] + " | "), HasSubstr("cannot decode")),
                          AllOf(StartsWith(names[5] + " | "), HasSubstr("image file not found"))));
  EXPECT_THAT(
      reasons(dir_run),
      ElementsAre(AllOf(StartsWith(names[2] + " | "), HasSubstr((images / names[2]).string())),
                  AllOf(StartsWith(names[4] + " | "), HasSubstr((images / names[4]).string()))));
  for (const RunSummary* s : {&stdin_run, &dir_run}) {
    EXPECT_EQ(s->frames_seen, 6);
    ASSERT_EQ(s->key_frames.size(), clean.key_frames.size());
    for (std::size_t k = 0; k < clean.key_frames.size(); ++k)
      EXPECT_EQ(s->key_frames[k].name, clean.key_frames[k].name);
  }
  for (const auto& k : clean.key_frames) {
    const std::string stem = fs::path(k.name).stem().string();
    const std::string want = FileBytes(root_ / "out_follow_clean" / stem / "depth.pfm");
    ASSERT_FALSE(want.empty());
    EXPECT_EQ(FileBytes(root_ / "out_follow_stdin" / stem / "depth.pfm"), want) << stem;
    EXPECT_EQ(FileBytes(root_ / "out_follow_dir" / stem / "depth.pfm"), want) << stem;
  }
  // The summary lists each skipped frame once.
  const auto summary =
      nlohmann::json::parse(FileBytes(root_ / "out_follow_stdin" / "summary.json"));
  ASSERT_EQ(summary["skipped_frames"].size(), 4u);
  EXPECT_EQ(summary["skipped_frames"][1]["name"], names[3]);
}

}  // namespace
}  // namespace skysweep::pipeline
