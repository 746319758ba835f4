// End to end: a two-epoch synthetic flight (synth --changes) run against its city model, with the
// ground-truth masks as the detector's boxes; the fused labels match the exact ones.
#include "skysweep/pipeline/change_run.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <set>
#include <thread>

#include "skysweep/core/error.h"
#include "skysweep/io/image_io.h"
#include "skysweep/io/roi_json.h"
#include "skysweep/io/roi_mask.h"
#include "skysweep/pipeline/pipeline.h"
#include "skysweep/synth/synth.h"

namespace skysweep::pipeline {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

json ReadJson(const fs::path& p) {
  std::ifstream f(p);
  return json::parse(f);
}

class ChangeRunTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = fs::temp_directory_path() / ("skysweep_change_run_" + std::to_string(::getpid()));
    fs::remove_all(root_);
    synth::FlightOptions fo;
    fo.frames = 13;
    fo.changes_seed = 410;
    synth::RunSynthFlight(fo, 410, (root_ / "flight").string());
    // A perfect detector: each frame's building masks as boxes with outlines.
    fs::create_directories(root_ / "rois");
    for (const auto& e : fs::directory_iterator(root_ / "flight" / "masks")) {
      const cv::Mat m16 = cv::imread(e.path().string(), cv::IMREAD_UNCHANGED);
      ASSERT_EQ(m16.type(), CV_16U);
      ImageU16 mask(m16.cols, m16.rows, 1);
      for (int y = 0; y < m16.rows; ++y)
        for (int x = 0; x < m16.cols; ++x) mask(x, y) = m16.at<std::uint16_t>(y, x);
      std::map<int, std::array<int, 4>> boxes;
      for (int y = 0; y < mask.height(); ++y)
        for (int x = 0; x < mask.width(); ++x) {
          const int id = mask(x, y);
          if (id == 0) continue;
          auto [it, fresh] = boxes.emplace(id, std::array<int, 4>{x, y, x + 1, y + 1});
          auto& b = it->second;
          b = {std::min(b[0], x), std::min(b[1], y), std::max(b[2], x + 1), std::max(b[3], y + 1)};
        }
      RoiList list;
      list.image = e.path().stem().string() + ".png";
      list.width = mask.width();
      list.height = mask.height();
      for (const auto& [id, b] : boxes) {
        if ((b[2] - b[0]) * (b[3] - b[1]) < 100) continue;
        Roi r(b[0], b[1], b[2], b[3]);
        ImageU8 m(b[2] - b[0], b[3] - b[1], 1);
        for (int y = b[1]; y < b[3]; ++y)
          for (int x = b[0]; x < b[2]; ++x) m(x - b[0], y - b[1]) = mask(x, y) == id;
        r.outline = TraceOutline(m.view(), MaskGrid{double(b[0]), double(b[1])}, 0.0);
        list.rois.push_back(r);
      }
      WriteRoiJson((root_ / "rois" / (e.path().stem().string() + ".json")).string(), list);
    }
  }
  static void TearDownTestSuite() { fs::remove_all(root_); }
  static inline fs::path root_;
};

TEST_F(ChangeRunTest, LabelsMatchTheGroundTruth) {
  RunOptions o;
  o.sparse_dir = (root_ / "flight" / "sparse").string();
  o.images_dir = (root_ / "flight" / "images").string();
  o.out_dir = (root_ / "out").string();
  o.rois_dir = (root_ / "rois").string();
  o.city_model = (root_ / "flight" / "city_model" / "city.gml").string();
  o.city_transform = (root_ / "flight" / "city_model" / "transform.json").string();
  o.num_threads = 2;  // depth.scale stays at its 0.5: the city model brings scale 1
  const RunSummary s = RunPipeline(o);
  ASSERT_EQ(s.key_frames.size(), 9u);
  const json truth = ReadJson(root_ / "flight" / "city_model" / "changes_gt.json");
  const json result = ReadJson(root_ / "out" / "changes.json");
  std::set<std::string> key_frames;
  for (const auto& k : s.key_frames) key_frames.insert(k.name);
  auto seen = [&](const json& t) {
    for (const auto& f : t["frames"])
      if (key_frames.count(f.get<std::string>())) return true;
    return false;
  };
  std::map<std::string, json> by_id;
  for (const auto& b : result["buildings"]) by_id[b["id"].get<std::string>()] = b;
  int unchanged = 0, false_alarms = 0, changed = 0;
  for (const auto& t : truth["buildings"]) {
    if (!seen(t)) continue;
    const json& r = by_id.at(t["id"].get<std::string>());
    const std::string label = t["label"], got = r["label"];
    if (label == "unchanged") {
      ++unchanged;
      EXPECT_NE(got, "demolished") << t["id"];
      false_alarms += got == "height_changed";
    } else if (label == "demolished") {
      ++changed;
      EXPECT_EQ(got, "demolished") << t["id"];
    } else if (std::abs(t["dh_m"].get<double>()) >= 2.5) {
      ++changed;
      EXPECT_EQ(got, "height_changed") << t["id"];
      EXPECT_NEAR(r["dh_m"].get<double>(), t["dh_m"].get<double>(), 1.0) << t["id"];
    }
  }
  EXPECT_GE(unchanged, 5);
  EXPECT_GE(changed, 2);
  EXPECT_LE(false_alarms, 1);
  // New buildings: each seen one found, its centre inside the true footprint (+3 m).
  int new_seen = 0;
  for (const auto& t : truth["new"]) {
    if (!seen(t)) continue;
    ++new_seen;
    double x0 = 1e300, y0 = 1e300, x1 = -1e300, y1 = -1e300;
    for (const auto& p : t["footprint"]) {
      x0 = std::min(x0, p[0].get<double>() - 3);
      x1 = std::max(x1, p[0].get<double>() + 3);
      y0 = std::min(y0, p[1].get<double>() - 3);
      y1 = std::max(y1, p[1].get<double>() + 3);
    }
    bool found = false;
    for (const auto& n : result["new"]) {
      double cx = 0, cy = 0;
      for (const auto& p : n["footprint"]) {
        cx += p[0].get<double>() / n["footprint"].size();
        cy += p[1].get<double>() / n["footprint"].size();
      }
      found |= cx >= x0 && cx <= x1 && cy >= y0 && cy <= y1;
    }
    EXPECT_TRUE(found) << t["id"];
  }
  EXPECT_GE(new_seen, 1);
  // The files: per key-frame change.json / change.png, the counts in summary.json, the report.
  for (const auto& k : s.key_frames) {
    const fs::path dir = root_ / "out" / fs::path(k.name).stem();
    EXPECT_TRUE(fs::is_regular_file(dir / "change.json")) << dir;
    EXPECT_TRUE(fs::is_regular_file(dir / "change.png")) << dir;
    EXPECT_GT(k.timings.Get("change.compare"), 0.0);
  }
  const json summary = ReadJson(root_ / "out" / "summary.json");
  EXPECT_EQ(summary["changes"]["new"], result["counts"]["new"]);
  EXPECT_EQ(summary["options"]["depth"]["scale"], 1.0);
  std::ifstream html(root_ / "out" / "report.html");
  const std::string report((std::istreambuf_iterator<char>(html)), {});
  EXPECT_NE(report.find("Changes against the city model"), std::string::npos);

  // The same analysis over the written folder (skysweep change --run) finds the same changes.
  ChangeRunOptions c;
  c.run_dir = o.out_dir;
  c.city_model = o.city_model;
  c.city_transform = o.city_transform;
  const change::ChangeSummary again = AnalyseRunFolder(c);
  ASSERT_EQ(again.buildings.size(), result["buildings"].size());
  for (std::size_t i = 0; i < again.buildings.size(); ++i) {
    const std::string label = result["buildings"][i]["label"];
    if (label == "demolished" || label == "height_changed") {
      EXPECT_EQ(change::ToString(again.buildings[i].label), label) << again.buildings[i].id;
    }
  }
  EXPECT_EQ(again.new_buildings.size(), result["new"].size());

  // With a correct registration the refinement keeps it (within the depth's own error): the
  // median residual does not grow, the transform moves by less than the depth error.
  c.refine_registration = true;
  AnalyseRunFolder(c);
  const json refined = ReadJson(root_ / "out" / "changes.json");
  ASSERT_TRUE(refined.contains("registration"));
  EXPECT_LE(refined["registration"]["median_residual_after_m"].get<double>(),
            refined["registration"]["median_residual_before_m"].get<double>());
  const json t = ReadJson(root_ / "out" / "transform_refined.json");
  double moved = 0;
  for (int i = 0; i < 3; ++i) moved += std::pow(t["translation"][i].get<double>(), 2);
  EXPECT_LT(std::sqrt(moved), 0.5);
}

// A run stopped after two key-frames and resumed fuses the same changes as one that ran through:
// the change evidence of the finished key-frames comes back from the saved state.
TEST_F(ChangeRunTest, ResumeAfterAStopFusesTheSameChanges) {
  RunOptions o;
  o.sparse_dir = (root_ / "flight" / "sparse").string();
  o.images_dir = (root_ / "flight" / "images").string();
  o.out_dir = (root_ / "resume_ref").string();
  o.rois_dir = (root_ / "rois").string();
  o.city_model = (root_ / "flight" / "city_model" / "city.obj").string();
  o.city_transform = (root_ / "flight" / "city_model" / "transform.json").string();
  o.depth.scale = 1.0;
  o.key_every = 2;
  o.num_threads = 2;
  o.write_report = false;
  RunPipeline(o);
  o.out_dir = (root_ / "resumed").string();
  std::atomic<bool> stop{false};
  std::thread watcher([&] {
    const fs::path journal = root_ / "resumed" / ".skysweep" / "journal.jsonl";
    for (int i = 0; i < 20000 && !stop; ++i) {
      std::ifstream in(journal);
      const std::string text((std::istreambuf_iterator<char>(in)),
                             std::istreambuf_iterator<char>());
      if (std::count(text.begin(), text.end(), '\n') >= 2) stop = true;
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    }
  });
  const RunSummary stopped = RunPipeline(o, &stop);
  stop = true;
  watcher.join();
  o.resume = true;
  const RunSummary s = RunPipeline(o);
  EXPECT_GE(s.resumed_key_frames, 2);
  EXPECT_EQ(s.resumed_key_frames, static_cast<int>(stopped.key_frames.size()));
  EXPECT_EQ(ReadJson(root_ / "resumed" / "changes.json"),
            ReadJson(root_ / "resume_ref" / "changes.json"));
  for (const auto& k : s.key_frames) {
    const std::string stem = fs::path(k.name).stem().string();
    EXPECT_EQ(ReadJson(root_ / "resumed" / stem / "change.json"),
              ReadJson(root_ / "resume_ref" / stem / "change.json"))
        << stem;
  }
}

// The carried state (the fused change evidence) cut short or with a flipped bit: nothing after
// it can be continued, so every key-frame is computed again, to the uninterrupted run's result.
TEST_F(ChangeRunTest, DamagedStateFileIsComputedAgainFromTheStart) {
  RunOptions o;
  o.sparse_dir = (root_ / "flight" / "sparse").string();
  o.images_dir = (root_ / "flight" / "images").string();
  o.rois_dir = (root_ / "rois").string();
  o.city_model = (root_ / "flight" / "city_model" / "city.obj").string();
  o.city_transform = (root_ / "flight" / "city_model" / "transform.json").string();
  o.depth.scale = 1.0;
  o.key_every = 4;
  o.num_threads = 2;
  o.write_report = false;
  o.out_dir = (root_ / "state_ref").string();
  const RunSummary reference = RunPipeline(o);
  ASSERT_GE(reference.key_frames.size(), 2u);
  const auto state_file = [](const fs::path& out) {
    for (const auto& e : fs::directory_iterator(out / ".skysweep"))
      if (e.path().filename().string().rfind("state-", 0) == 0) return e.path();
    return fs::path();
  };
  ASSERT_FALSE(state_file(root_ / "state_ref").empty());
  for (const std::string damage : {"cut", "flip"}) {
    const fs::path out = root_ / ("state_" + damage);
    fs::remove_all(out);
    fs::copy(root_ / "state_ref", out, fs::copy_options::recursive);
    fs::remove(out / "changes.json");
    const fs::path state = state_file(out);
    if (damage == "cut") {
      fs::resize_file(state, fs::file_size(state) - 3);
    } else {
      std::string bytes = ReadFileToString(state.string());
      bytes[bytes.size() / 2] ^= 0x10;
      std::ofstream(state, std::ios::binary | std::ios::trunc) << bytes;
    }
    o.out_dir = out.string();
    o.resume = true;
    const RunSummary s = RunPipeline(o);
    EXPECT_EQ(s.resumed_key_frames, 0) << damage;
    EXPECT_EQ(s.key_frames.size(), reference.key_frames.size()) << damage;
    EXPECT_EQ(ReadJson(out / "changes.json"), ReadJson(root_ / "state_ref" / "changes.json"))
        << damage;
  }
}

TEST_F(ChangeRunTest, BadCityModelEndsTheRunBeforeAnyKeyFrame) {
  RunOptions o;
  o.sparse_dir = (root_ / "flight" / "sparse").string();
  o.images_dir = (root_ / "flight" / "images").string();
  o.out_dir = (root_ / "bad").string();
  o.rois_dir = (root_ / "rois").string();
  o.city_model = (root_ / "none.obj").string();
  try {
    RunPipeline(o);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("none.obj: city model not found"), std::string::npos)
        << e.what();
  }
  EXPECT_FALSE(fs::exists(root_ / "bad" / "000002"));
  o.city_model.clear();
  o.city_transform = "t.json";
  EXPECT_EQ(o.Validate().field, "city_transform");
  EXPECT_NE(o.Validate().detail.find("needs a city model"), std::string::npos);
  o.city_model = "city.obj";
  o.change.min_lod_m = -1;
  EXPECT_EQ(o.Validate().field, "change.min_lod_m");
  EXPECT_EQ(o.Validate().detail, "= -1 must be in (0, 100)");
}

// A city model brings full-resolution depth wherever the run starts (CLI, Python, JSON, key-frame
// jobs): RunOptions::Resolved applies city_model_depth_scale; 0 keeps depth.scale.
TEST(RunOptionsTest, ACityModelBringsFullResolutionDepth) {
  RunOptions o;
  o.sparse_dir = "sparse";
  o.images_dir = "images";
  o.out_dir = "out";
  o.depth.scale = 0.5;
  EXPECT_EQ(o.Resolved().depth.scale, 0.5);  // no city model
  o.city_model = "city.obj";
  EXPECT_EQ(o.Resolved().depth.scale, 1.0);
  o.city_model_depth_scale = 0.75;
  EXPECT_EQ(o.Resolved().depth.scale, 0.75);
  o.city_model_depth_scale = 0;
  EXPECT_EQ(o.Resolved().depth.scale, 0.5);
  o.city_model_depth_scale = 1.5;
  EXPECT_EQ(o.Validate().field, "city_model_depth_scale");
  o.city_model_depth_scale = -1;
  EXPECT_EQ(o.Validate().field, "city_model_depth_scale");
  o.city_model_depth_scale = 0.75;
  json j;
  to_json(j, o);
  RunOptions back;
  from_json(j, back);
  EXPECT_EQ(back.city_model_depth_scale, 0.75);
  EXPECT_EQ(back.Resolved().depth.scale, 0.75);
}

}  // namespace
}  // namespace skysweep::pipeline
