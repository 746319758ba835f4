// RunOptions::resume: a run that lost its last key-frames (as a kill leaves it) continues to the
// same files; damaged key-frames are redone; other options are refused; one writer per folder.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>

#include "roi_tracker.h"
#include "run_journal.h"
#include "skysweep/core/error.h"
#include "skysweep/io/image_io.h"
#include "skysweep/pipeline/pipeline.h"
#include "skysweep/synth/synth.h"
#include "test_roi_files.h"

namespace skysweep::pipeline {
namespace {

namespace fs = std::filesystem;

// {key-frame folder / file: bytes} of a run folder (hidden entries left out).
std::map<std::string, std::string> KeyFrameFiles(const fs::path& out) {
  std::map<std::string, std::string> files;
  for (const auto& dir : fs::directory_iterator(out)) {
    const std::string name = dir.path().filename().string();
    if (name[0] == '.' || !dir.is_directory()) continue;
    for (const auto& f : fs::directory_iterator(dir.path())) {
      files[name + "/" + f.path().filename().string()] = ReadFileToString(f.path().string());
    }
  }
  return files;
}

// Keeps the journal's first `keep` lines plus the start of the next (a write cut short).
void CutJournal(const fs::path& out, int keep) {
  const fs::path path = out / ".skysweep" / "journal.jsonl";
  std::istringstream in(ReadFileToString(path.string()));
  std::string line, text;
  for (int i = 0; i < keep && std::getline(in, line); ++i) text += line + "\n";
  if (std::getline(in, line)) text += line.substr(0, line.size() / 2);
  std::ofstream(path, std::ios::trunc) << text;
}

class ResumeTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = fs::temp_directory_path() / ("skysweep_resume_" + std::to_string(::getpid()));
    fs::remove_all(root_);
    fs::create_directories(root_);
    synth::FlightOptions fo;
    fo.frames = 9;
    fo.width = 240;
    fo.height = 135;
    const std::vector<synth::RenderedFrame> frames =
        test_support::WriteTestFlight(fo, 11, root_ / "flight");
    test_support::WriteGroundTruthRoiFiles(frames, root_ / "rois", 0.9f, true);
    RunPipeline(Options("reference"));
    reference_ = KeyFrameFiles(root_ / "reference");
  }
  static void TearDownTestSuite() { fs::remove_all(root_); }

  static RunOptions Options(const std::string& out) {
    RunOptions o;
    o.sparse_dir = (root_ / "flight" / "sparse").string();
    o.images_dir = (root_ / "flight" / "images").string();
    o.out_dir = (root_ / out).string();
    o.rois_dir = (root_ / "rois").string();
    o.depth.plane_sets[0].num_planes = 32;
    o.num_threads = 2;
    return o;
  }
  // A copy of the reference run as a kill after `keep` key-frames leaves it: the journal cut
  // inside the next line, the later folders gone, a half-written folder and file left behind.
  static fs::path Interrupted(const std::string& name, int keep) {
    const fs::path out = root_ / name;
    fs::remove_all(out);
    fs::copy(root_ / "reference", out, fs::copy_options::recursive);
    CutJournal(out, keep);
    const RunSummary s = RunPipelineSummary();
    for (std::size_t i = keep; i < s.key_frames.size(); ++i) {
      fs::remove_all(out / fs::path(s.key_frames[i].name).stem());
    }
    fs::create_directories(out / ".000006.tmp-99999");
    std::ofstream(out / ".000006.tmp-99999" / "depth.pfm") << "Pf\n";
    std::ofstream(out / ".summary.tmp123_0.json") << "{";
    return out;
  }
  static RunSummary RunPipelineSummary() {
    RunSummary s;
    std::ifstream in(root_ / "reference" / "summary.json");
    const auto j = nlohmann::json::parse(in);
    for (const auto& k : j.at("key_frames")) s.key_frames.push_back(SummaryFromJson(k, "t"));
    return s;
  }

  static inline fs::path root_;
  static inline std::map<std::string, std::string> reference_;
};

TEST_F(ResumeTest, ResumeAfterAKillGivesTheUninterruptedFiles) {
  ASSERT_EQ(RunPipelineSummary().key_frames.size(), 5u);
  const fs::path out = Interrupted("cut", 2);
  // The finished key-frames are taken over, not rewritten: a file added to one stays.
  std::ofstream(out / "000003" / "marker") << "kept";
  RunOptions o = Options("cut");
  o.resume = true;
  const RunSummary s = RunPipeline(o);
  EXPECT_EQ(s.resumed_key_frames, 2);
  ASSERT_EQ(s.key_frames.size(), 5u);
  EXPECT_TRUE(fs::exists(out / "000003" / "marker"));
  fs::remove(out / "000003" / "marker");
  EXPECT_EQ(KeyFrameFiles(out), reference_);
  EXPECT_FALSE(fs::exists(out / ".000006.tmp-99999"));
  EXPECT_FALSE(fs::exists(out / ".summary.tmp123_0.json"));
  // The summary and the report cover the whole sequence.
  const RunSummary listed = [&] {
    RunSummary r;
    std::ifstream in(out / "summary.json");
    const auto j = nlohmann::json::parse(in);
    EXPECT_EQ(j.at("totals").at("resumed_key_frames").get<int>(), 2);
    for (const auto& k : j.at("key_frames")) r.key_frames.push_back(SummaryFromJson(k, "t"));
    return r;
  }();
  ASSERT_EQ(listed.key_frames.size(), 5u);
  for (std::size_t i = 0; i < 5; ++i) {
    EXPECT_EQ(listed.key_frames[i].name, RunPipelineSummary().key_frames[i].name);
  }
  const std::string report = ReadFileToString((out / "report.html").string());
  for (const auto& k : listed.key_frames) {
    EXPECT_NE(report.find(fs::path(k.name).stem().string() + "/thumb_depth.jpg"),
              std::string::npos);
  }
}

TEST_F(ResumeTest, DamagedKeyFrameAndWhatFollowsAreRedone) {
  const fs::path out = Interrupted("damaged", 4);
  // The third key-frame's depth map cut short (a write the disk lost).
  const fs::path depth = out / "000004" / "depth.pfm";
  fs::resize_file(depth, fs::file_size(depth) / 2);
  RunOptions o = Options("damaged");
  o.resume = true;
  const RunSummary s = RunPipeline(o);
  EXPECT_EQ(s.resumed_key_frames, 2);
  EXPECT_EQ(KeyFrameFiles(out), reference_);
}

std::vector<std::string> JournalLines(const fs::path& out) {
  std::istringstream in(ReadFileToString((out / ".skysweep" / "journal.jsonl").string()));
  std::vector<std::string> lines;
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

void WriteJournal(const fs::path& out, const std::vector<std::string>& lines) {
  std::ofstream f(out / ".skysweep" / "journal.jsonl", std::ios::trunc);
  for (const std::string& line : lines) f << line << "\n";
}

TEST_F(ResumeTest, JournalLineOfAnotherRunOrOutOfOrderAndWhatFollowsAreRedone) {
  // An interrupted run whose first four journal lines `edit` changes, resumed: the key-frames it
  // takes over; its files must be the uninterrupted run's.
  const auto resumed_after = [&](const std::string& name,
                                 const std::function<void(std::vector<std::string>*)>& edit) {
    const fs::path out = Interrupted(name, 4);
    std::vector<std::string> lines = JournalLines(out);
    EXPECT_GE(lines.size(), 4u);
    lines.resize(4);
    edit(&lines);
    WriteJournal(out, lines);
    RunOptions o = Options(name);
    o.resume = true;
    const int resumed = RunPipeline(o).resumed_key_frames;
    EXPECT_EQ(KeyFrameFiles(out), reference_) << name;
    return resumed;
  };
  // A second run with the same options writes the same files, but it is another run.
  RunPipeline(Options("second"));
  const std::vector<std::string> second = JournalLines(root_ / "second");
  ASSERT_EQ(second.size(), 5u);
  EXPECT_EQ(resumed_after("mixed",
                          [&](std::vector<std::string>* lines) {
                            EXPECT_NE((*lines)[2], second[2]);  // the run's id differs
                            (*lines)[2] = second[2];
                          }),
            2);
  // A line repeated (out of sequence order): the key-frames before it are kept.
  EXPECT_EQ(
      resumed_after("repeated", [](std::vector<std::string>* lines) { (*lines)[3] = (*lines)[1]; }),
      3);
  // A line naming a file outside its folder, or a state file elsewhere, is not taken.
  const fs::path escaping = root_ / "escaping";
  EXPECT_EQ(resumed_after("escaping",
                          [&](std::vector<std::string>* lines) {
                            nlohmann::json j = nlohmann::json::parse((*lines)[1]);
                            j["files"]["../summary.json"] =
                                fs::file_size(escaping / "summary.json");
                            (*lines)[1] = j.dump();
                            j = nlohmann::json::parse((*lines)[2]);
                            j["state"] = "../../secret";
                            (*lines)[2] = j.dump();
                          }),
            1);
}

TEST_F(ResumeTest, OtherOptionsAreRefusedNamingTheOption) {
  Interrupted("other", 2);
  RunOptions o = Options("other");
  o.resume = true;
  o.key_every = 2;
  try {
    RunPipeline(o);
    FAIL() << "resumed with another key_every";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "key_every");
    EXPECT_NE(std::string(e.detail()).find("is 2 but was 1 in the interrupted run: cannot resume"),
              std::string::npos)
        << e.what();
  }
  o.key_every = 1;
  o.depth.plane_sets[0].num_planes = 40;
  EXPECT_THROW(RunPipeline(o), InputError);
  // Options that do not change the outputs may differ.
  o.depth.plane_sets[0].num_planes = 32;
  o.background_writes = false;
  o.decode_ahead_frames = 0;
  EXPECT_EQ(RunPipeline(o).resumed_key_frames, 2);
  EXPECT_EQ(KeyFrameFiles(root_ / "other"), reference_);
}

TEST_F(ResumeTest, WithoutAnEarlierRunItStartsAfresh) {
  RunOptions o = Options("fresh");
  o.resume = true;
  const RunSummary s = RunPipeline(o);
  EXPECT_EQ(s.resumed_key_frames, 0);
  EXPECT_EQ(KeyFrameFiles(root_ / "fresh"), reference_);
  // A run without resume into a finished folder computes everything again.
  o.resume = false;
  EXPECT_EQ(RunPipeline(o).resumed_key_frames, 0);
  EXPECT_EQ(KeyFrameFiles(root_ / "fresh"), reference_);
}

// Every field survives the JSON round trip (Python pickles RunOptions through it); unknown keys
// and bad values are refused naming them.
TEST(RunOptionsTest, JsonRoundTripAndErrors) {
  RunOptions o;
  o.sparse_dir = "s";
  o.images_dir = "i";
  o.out_dir = "o";
  o.resume = true;
  o.key_every = 3;
  o.score_threshold = 0.37f;
  o.follow = FollowMode::kDirectory;
  o.follow_max_backlog = 9;
  o.min_depth = 10.125;
  o.max_depth = 99.5;
  o.depth.plane_sets[0].num_planes = 48;
  o.outputs.ply = false;
  o.city_model = "city.gml";
  o.change.min_lod_m = 1.25;
  o.background_writes = false;
  const nlohmann::json j = o;
  const RunOptions back = j.get<RunOptions>();
  EXPECT_EQ(nlohmann::json(back), j);
  EXPECT_EQ(back.score_threshold, 0.37f);
  EXPECT_EQ(back.follow, FollowMode::kDirectory);
  EXPECT_EQ(back.outputs.ToString(), "depth,confidence,png");
  const auto error = [](const char* text) {
    try {
      nlohmann::json::parse(text).get<RunOptions>();
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("no error");
  };
  EXPECT_EQ(error(R"({"key_evry": 2})"), "unknown run option 'key_evry'");
  EXPECT_NE(error(R"({"follow": "sometimes"})").find("follow must be 'off'"), std::string::npos);
  EXPECT_NE(error(R"({"outputs": "depth,video"})").find("unknown output 'video'"),
            std::string::npos);
  EXPECT_NE(error(R"({"key_every": "two"})").find("key_every"), std::string::npos);
}

TEST(OutputLockTest, SecondWriterIsRefusedUntilTheFirstEnds) {
  const fs::path dir = fs::temp_directory_path() / ("skysweep_lock_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  {
    OutputLock first(dir.string());
    try {
      OutputLock second(dir.string());
      FAIL() << "two writers";
    } catch (const InputError& e) {
      EXPECT_EQ(std::string(e.what()), dir.string() + ": another skysweep run (pid " +
                                           std::to_string(::getpid()) +
                                           ") is writing into this folder");
    }
  }
  EXPECT_NO_THROW(OutputLock again(dir.string()));
  fs::remove_all(dir);
}

TEST(RoiTrackerStateTest, SavedStateRestoresTheTrackerAndTruncationIsAnError) {
  RoiTracker tracker(RoiTrackerOptions{});
  const Camera camera = Camera::FromIntrinsics(100, 100, 32, 24, 64, 48);
  ImageF32 depth(64, 48, 1);
  depth.Fill(20.0f);
  Roi box;
  box.x0 = 10;
  box.y0 = 10;
  box.x1 = 40;
  box.y1 = 30;
  box.score = 0.9f;
  tracker.DetectorRan(camera);
  const std::vector<Roi> merged = tracker.Merge({box}, {});
  tracker.Update(merged, 64, 48, depth.view(), camera);
  ASSERT_EQ(tracker.num_buildings(), 1);
  const std::string state = tracker.SaveState();
  RoiTracker restored(RoiTrackerOptions{});
  restored.LoadState(state, "state");
  EXPECT_EQ(restored.SaveState(), state);
  EXPECT_EQ(restored.Predict(camera).size(), tracker.Predict(camera).size());
  EXPECT_EQ(restored.NeedsDetection(camera, 20.0, {}), tracker.NeedsDetection(camera, 20.0, {}));
  try {
    restored.LoadState(std::string_view(state).substr(0, state.size() - 5), "S");
    FAIL() << "truncated state loaded";
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("S: ", 0), 0u) << e.what();
  }
}

}  // namespace
}  // namespace skysweep::pipeline
