// Runs the built skysweep binary: --help for every command, and bad inputs that must end with one
// line on stderr, a non-zero exit and no output left behind.
#include <fcntl.h>
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <utility>

namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

class TempDir {
 public:
  TempDir() {
    const auto stamp = std::chrono::steady_clock::now().time_since_epoch().count();
    path_ = fs::temp_directory_path() /
            ("skysweep_cli_test_" + std::to_string(::getpid()) + "_" + std::to_string(stamp));
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  std::string operator/(const std::string& name) const { return (path_ / name).string(); }
  const fs::path& path() const { return path_; }

 private:
  fs::path path_;
};

struct Result {
  int code = -1;
  std::string out, err;
  // Lines of stderr that are not progress or info lines.
  int ErrorLines() const {
    std::istringstream lines(err);
    int n = 0;
    for (std::string line; std::getline(lines, line);) n += line.rfind("[info]", 0) != 0;
    return n;
  }
  int ErrLines() const {
    int n = 0;
    for (char c : err) n += c == '\n';
    if (!err.empty() && err.back() != '\n') ++n;
    return n;
  }
};

std::string Slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

void WriteFile(const fs::path& p, const std::string& text) {
  fs::create_directories(p.parent_path());
  std::ofstream out(p, std::ios::binary);
  out << text;
}

// Binary PPM (OpenCV reads it), so this test needs no image library.
void WritePpm(const fs::path& p, int w, int h) {
  std::string data = "P6\n" + std::to_string(w) + " " + std::to_string(h) + "\n255\n";
  data.append(static_cast<std::size_t>(w) * h * 3, '\x40');
  WriteFile(p, data);
}

std::string CameraText(double cx, int w = 32, int h = 24) {
  std::ostringstream s;
  s << "30 0 16\n0 31 12\n0 0 1\n0 0 0\n1 0 0\n0 0 1\n0 -1 0\n"
    << cx << " -10 1\n"
    << w << " " << h << "\n";
  return s.str();
}

// `env`: variable assignments put before the command ("NAME='value' ...").
Result RunSkysweep(const std::string& args, const std::string& env = "") {
  static int counter = 0;
  const fs::path base =
      fs::temp_directory_path() /
      ("skysweep_cli_run_" + std::to_string(::getpid()) + "_" + std::to_string(counter++));
  const std::string cmd = env + " '" + SKYSWEEP_BINARY + "' " + args + " > '" + base.string() +
                          ".out' 2> '" + base.string() + ".err'";
  const int status = std::system(cmd.c_str());
  Result r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = Slurp(base.string() + ".out");
  r.err = Slurp(base.string() + ".err");
  fs::remove(base.string() + ".out");
  fs::remove(base.string() + ".err");
  return r;
}

void MakeDataSet(const TempDir& tmp, int n = 5) {
  for (int i = 0; i < n; ++i) {
    const std::string name = "000" + std::to_string(i) + ".ppm";
    WritePpm(tmp.path() / "ds/images" / name, 32, 24);
    WriteFile(tmp.path() / "ds/gt_dense_cameras" / (name + ".camera"), CameraText(2.0 * i));
  }
}

TEST(CliTest, HelpListsCommands) {
  const Result r = RunSkysweep("--help");
  EXPECT_EQ(r.code, 0);
  EXPECT_THAT(r.out, HasSubstr("info"));
  EXPECT_THAT(r.out, HasSubstr("import"));
  const Result none = RunSkysweep("");
  EXPECT_NE(none.code, 0);
  const Result unknown = RunSkysweep("frobnicate");
  EXPECT_NE(unknown.code, 0);
  EXPECT_THAT(unknown.err, HasSubstr("unknown command 'frobnicate'"));
}

TEST(CliTest, EverySubcommandHasHelp) {
  const Result info = RunSkysweep("info --help");
  EXPECT_EQ(info.code, 0);
  EXPECT_THAT(info.out, HasSubstr("--sparse"));
  EXPECT_THAT(info.out, HasSubstr("--strict"));
  const Result import = RunSkysweep("import --help");
  EXPECT_EQ(import.code, 0);
  EXPECT_THAT(import.out, HasSubstr("strecha"));
  const Result strecha = RunSkysweep("import strecha --help");
  EXPECT_EQ(strecha.code, 0);
  EXPECT_THAT(strecha.out, HasSubstr("--out"));
}

TEST(CliTest, ImportThenInfo) {
  TempDir tmp;
  MakeDataSet(tmp);
  const Result imp =
      RunSkysweep("import strecha '" + tmp / "ds" + "' --out '" + tmp / "out/sparse" + "'");
  ASSERT_EQ(imp.code, 0) << imp.err;
  EXPECT_THAT(imp.out, HasSubstr("imported 5 images"));
  EXPECT_TRUE(fs::is_regular_file(tmp.path() / "out/sparse/cameras.txt"));
  EXPECT_TRUE(fs::is_regular_file(tmp.path() / "out/sparse/images.txt"));
  EXPECT_TRUE(fs::is_regular_file(tmp.path() / "out/sparse/points3D.txt"));
  const Result info = RunSkysweep("info --sparse '" + tmp / "out/sparse" + "' --images '" +
                                  tmp / "ds/images" + "'");
  ASSERT_EQ(info.code, 0) << info.err;
  EXPECT_THAT(info.out, HasSubstr("images: 5"));
  EXPECT_THAT(info.out, HasSubstr("0000.ppm"));
  EXPECT_THAT(info.out, HasSubstr("image sizes found: 32x24"));
  EXPECT_THAT(info.out, HasSubstr("inconsistencies: none"));
  EXPECT_TRUE(info.err.empty()) << info.err;
}

TEST(CliTest, InfoReportsInconsistenciesAndStrictFails) {
  TempDir tmp;
  MakeDataSet(tmp);
  ASSERT_EQ(RunSkysweep("import strecha '" + tmp / "ds" + "' --out '" + tmp / "sparse" + "'").code,
            0);
  fs::remove(tmp.path() / "ds/images/0002.ppm");
  WritePpm(tmp.path() / "ds/images/0003.ppm", 16, 12);
  const std::string args =
      "info --sparse '" + tmp / "sparse" + "' --images '" + tmp / "ds/images" + "'";
  const Result warn = RunSkysweep(args);
  EXPECT_EQ(warn.code, 0);
  EXPECT_THAT(warn.out, HasSubstr("inconsistencies: 2"));
  EXPECT_THAT(warn.out, HasSubstr("0002.ppm"));
  EXPECT_THAT(warn.out, HasSubstr("file is 16x12 but camera"));
  const Result strict = RunSkysweep(args + " --strict");
  EXPECT_EQ(strict.code, 1);
  EXPECT_EQ(strict.ErrLines(), 1) << strict.err;
  EXPECT_THAT(strict.err, HasSubstr("2 inconsistencies"));
}

TEST(CliTest, BadArgumentsGiveOneLine) {
  for (const char* args : {"info", "info --sparse", "info --bogus 1 --sparse x", "import",
                           "import strecha", "import strecha somedir", "import nosuchformat x"}) {
    const Result r = RunSkysweep(args);
    EXPECT_NE(r.code, 0) << args;
    EXPECT_EQ(r.ErrLines(), 1) << args << ": " << r.err;
  }
}

// The detector commands run in the LibTorch module; when it cannot be loaded they say so in one
// line naming the module (or, in a build without LibTorch, that the build has none). `train`
// reads and checks its config first.
TEST(CliTest, DetectorCommandsWithoutTheLibTorchModuleGiveOneLine) {
  TempDir tmp;
  WriteFile(tmp.path() / "not_a_module.so", "text\n");
  WriteFile(
      tmp.path() / "c.json",
      R"({"datasets": [{"type": "coco", "annotations": "a.json"}], "output_model": "m.skym"})");
  const std::string train = "train --config '" + tmp / "c.json" + "'";
  for (const std::string& module : {tmp / "missing.so", tmp / "not_a_module.so"}) {
    for (const std::string& args : {std::string("detect --model m.skym --image i.png --out o.json"),
                                    train, std::string("import tfjs-backbone m.json --out b.pt")}) {
      const Result r = RunSkysweep(args, "SKYSWEEP_TORCH_MODULE='" + module + "'");
      EXPECT_EQ(r.code, 1) << args;
      EXPECT_EQ(r.ErrLines(), 1) << args << ": " << r.err;
      const bool without_torch = r.err.find("built without LibTorch") != std::string::npos;
      if (!without_torch) {
        EXPECT_THAT(r.err, HasSubstr(module)) << args;
      }
    }
  }
}

// Commands that need no detector do not load LibTorch (about 110 MB and a second at start); the
// dynamic loader's log (glibc LD_DEBUG=libs) lists every library it initialises.
TEST(CliTest, CommandsWithoutTheDetectorDoNotLoadLibTorch) {
  TempDir tmp;
  MakeDataSet(tmp);
  for (const std::string& args :
       {std::string("--help"), "import strecha '" + tmp / "ds" + "' --out '" + tmp / "sparse" + "'",
        "info --sparse '" + tmp / "sparse" + "'"}) {
    const Result r = RunSkysweep(args, "LD_DEBUG=libs");
    EXPECT_EQ(r.code, 0) << args << ": " << r.err;
    EXPECT_THAT(r.err, HasSubstr("calling init")) << "no loader log for " << args;
    EXPECT_THAT(r.err, ::testing::Not(HasSubstr("libtorch"))) << args;
  }
}

TEST(CliTest, BadModelGivesOneLineNamingFileAndLine) {
  TempDir tmp;
  const Result missing = RunSkysweep("info --sparse '" + tmp / "nothing" + "'");
  EXPECT_EQ(missing.code, 1);
  EXPECT_EQ(missing.ErrLines(), 1) << missing.err;
  EXPECT_THAT(missing.err, HasSubstr("nothing"));
  WriteFile(tmp.path() / "m/cameras.txt", "# c\n1 PINHOLE 32 24 30 x 16 12\n");
  WriteFile(tmp.path() / "m/images.txt", "");
  const Result bad = RunSkysweep("info --sparse '" + tmp / "m" + "'");
  EXPECT_EQ(bad.code, 1);
  EXPECT_EQ(bad.ErrLines(), 1) << bad.err;
  EXPECT_THAT(bad.err, HasSubstr("cameras.txt:2"));
  WriteFile(tmp.path() / "m/cameras.txt", "1 OPENCV 32 24 30 30 16 12 0.1 0 0 0\n");
  const Result dist = RunSkysweep("info --sparse '" + tmp / "m" + "'");
  EXPECT_EQ(dist.code, 1);
  EXPECT_EQ(dist.ErrLines(), 1) << dist.err;
  EXPECT_THAT(dist.err, HasSubstr("OPENCV"));
}

TEST(CliTest, FailedImportLeavesNoOutput) {
  TempDir tmp;
  MakeDataSet(tmp);
  // Corrupt the last camera file: everything before it was valid.
  WriteFile(tmp.path() / "ds/gt_dense_cameras/0004.ppm.camera", "30 0 16\n0 31 12\ngarbage\n");
  const Result r =
      RunSkysweep("import strecha '" + tmp / "ds" + "' --out '" + tmp / "out/sparse" + "'");
  EXPECT_EQ(r.code, 1);
  EXPECT_EQ(r.ErrLines(), 1) << r.err;
  EXPECT_THAT(r.err, HasSubstr("0004.ppm.camera"));
  EXPECT_FALSE(fs::exists(tmp.path() / "out/sparse"));
  // Nothing half-made next to it either.
  std::error_code ec;
  int leftovers = 0;
  for (auto it = fs::directory_iterator(tmp.path() / "out", ec);
       !ec && it != fs::directory_iterator(); ++it) {
    ++leftovers;
  }
  EXPECT_EQ(leftovers, 0);
  // An existing (empty) output folder stays empty.
  fs::create_directories(tmp.path() / "existing");
  const Result r2 =
      RunSkysweep("import strecha '" + tmp / "ds" + "' --out '" + tmp / "existing" + "'");
  EXPECT_EQ(r2.code, 1);
  EXPECT_TRUE(fs::is_empty(tmp.path() / "existing"));
  // Corrupt image instead of camera.
  MakeDataSet(tmp);
  WriteFile(tmp.path() / "ds/images/0001.ppm", "P6\n32 24\n255\nshort");
  const Result r3 =
      RunSkysweep("import strecha '" + tmp / "ds" + "' --out '" + tmp / "out/sparse" + "'");
  EXPECT_EQ(r3.code, 1);
  EXPECT_EQ(r3.ErrLines(), 1) << r3.err;
  EXPECT_THAT(r3.err, HasSubstr("0001.ppm"));
  EXPECT_FALSE(fs::exists(tmp.path() / "out/sparse"));
}

TEST(CliTest, PlotPrWritesOnePngOrNothing) {
  TempDir tmp;
  WriteFile(tmp.path() / "a.csv", "recall,precision,score\n0.1,1,0.9\n0.5,0.8,0.5\n");
  WriteFile(tmp.path() / "b.csv", "recall,precision,score\n0.2,0.5,0.9\n0.4,0.4,0.5\n");
  WriteFile(tmp.path() / "bad.csv", "recall,precision,score\n0.1,1,0.9\n0.5,seven,0.5\n");
  const Result ok =
      RunSkysweep("plot-pr --curve 'A=" + tmp / "a.csv" + "' --curve 'B=" + tmp / "b.csv" +
                  "' --out '" + tmp / "pr.png" + "'");
  EXPECT_EQ(ok.code, 0) << ok.err;
  EXPECT_GT(fs::file_size(tmp.path() / "pr.png"), 1000u);
  const Result bad =
      RunSkysweep("plot-pr --curve 'A=" + tmp / "a.csv" + "' --curve 'B=" + tmp / "bad.csv" +
                  "' --out '" + tmp / "bad.png" + "'");
  EXPECT_EQ(bad.code, 1);
  EXPECT_EQ(bad.ErrLines(), 1) << bad.err;
  EXPECT_THAT(bad.err, HasSubstr("bad.csv:3"));
  EXPECT_FALSE(fs::exists(tmp.path() / "bad.png"));
  const Result missing =
      RunSkysweep("plot-pr --curve 'A=" + tmp / "none.csv" + "' --out '" + tmp / "m.png" + "'");
  EXPECT_EQ(missing.code, 1);
  EXPECT_THAT(missing.err, HasSubstr("none.csv: file not found"));
  const Result form =
      RunSkysweep("plot-pr --curve '" + tmp / "a.csv" + "' --out '" + tmp / "f.png" + "'");
  EXPECT_EQ(form.code, 1);
  EXPECT_THAT(form.err, HasSubstr("LABEL=path"));
}

// Invalid options found by the library are reported with the flag that sets the field, in one
// line, before any input is read.
TEST(CliTest, InvalidOptionsNameTheirFlag) {
  const std::string depth = "depth --sparse s --images i --ref r.png --out o ";
  const std::string run = "run --sparse s --images i --out o ";
  const std::string detect = "detect --model m.skym --image i.png --out o.json ";
  const std::string change = "change --run r --city-model c.obj ";
  const std::pair<std::string, std::string> cases[] = {
      {depth + "--scale 2", "skysweep depth: error: --scale = 2 must be in (0, 1]"},
      {depth + "--depth-range 0,5",
       "skysweep depth: error: --depth-range MIN = 0 must be > 0 (or the range 0, 0: from the "
       "sparse points)"},
      {depth + "--depth-range 5,1",
       "skysweep depth: error: --depth-range MAX = 1 must be finite and greater than the minimum "
       "(5)"},
      {depth + "--planes 600", "skysweep depth: error: --planes = 600 must be in [2, 512]"},
      {depth + "--p1 9 --p2 4", "skysweep depth: error: --p2 = 4 must be in [9, 1000] (P2 >= P1)"},
      {depth + "--ply-stride 0", "skysweep depth: error: --ply-stride = 0 must be in [1, 64]"},
      {depth + "--threads 300", "skysweep depth: error: --threads = 300 must be in [0, 256]"},
      {run + "--key-every 0", "skysweep run: error: --key-every = 0 must be >= 1"},
      {run + "--full --compare-full",
       "skysweep run: error: --compare-full needs RoIs to compare: it excludes depth for the whole "
       "image"},
      {run + "--city-transform t.json",
       "skysweep run: error: --city-transform needs a city model (the transform registers it)"},
      {run + "--city-model c.obj --change-min-lod 0",
       "skysweep run: error: --change-min-lod = 0 must be in (0, 100)"},
      {run + "--matching-upsampling 3",
       "skysweep run: error: --matching-upsampling = 3 must be 1 or 2"},
      {detect + "--boxes b.json --no-masks",
       "skysweep detect: error: --boxes asks for the outlines of the given boxes: masks must be "
       "on"},
      {detect + "--tile 32x540",
       "skysweep detect: error: --tile width = 32 must be >= 64 (tiles of at least 64x64)"},
      {detect + "--nms-iou 0", "skysweep detect: error: --nms-iou = 0 must be in (0, 1]"},
      {change + "--change-min-lod 0",
       "skysweep change: error: --change-min-lod = 0 must be in (0, 100)"},
  };
  for (const auto& [args, line] : cases) {
    const Result r = RunSkysweep(args);
    EXPECT_EQ(r.code, 1) << args;
    EXPECT_EQ(r.err, line + "\n") << args;
  }
}

// A small synthetic flight and the `skysweep run` arguments for it (no detector: --full).
std::string RunArgs(const TempDir& tmp, const std::string& out) {
  return "run --sparse '" + tmp / "f/sparse" + "' --images '" + tmp / "f/images" + "' --out '" +
         tmp / out + "' --full --planes 16 --outputs depth --no-report";
}

void MakeFlight(const TempDir& tmp) {
  const Result r = RunSkysweep("synth flight --seed 3 --frames 24 --width 96 --height 54 --out '" +
                               tmp / "f" + "'");
  ASSERT_EQ(r.code, 0) << r.err;
}

// depth.pfm of every key-frame folder, by folder.
std::map<std::string, std::string> DepthMaps(const fs::path& out) {
  std::map<std::string, std::string> maps;
  for (const auto& e : fs::directory_iterator(out)) {
    if (fs::is_regular_file(e.path() / "depth.pfm")) {
      maps[e.path().filename().string()] = Slurp(e.path() / "depth.pfm");
    }
  }
  return maps;
}

// A file size limit (ulimit -f, as a full disk) reached in the middle of a run: one line naming
// the file and the reason, a non-zero exit, the finished key-frames intact and nothing
// half-written; --resume then completes the run with the files of an unlimited run.
TEST(CliTest, WriteLimitEndsTheRunCleanlyAndResumeCompletesIt) {
  TempDir tmp;
  MakeFlight(tmp);
  ASSERT_EQ(RunSkysweep(RunArgs(tmp, "ref")).code, 0);
  const auto reference = DepthMaps(tmp.path() / "ref");
  ASSERT_EQ(reference.size(), 20u);
  // 16 blocks of 512 bytes: each depth map fits (5 KB), summary.json outgrows it (1 KB per
  // key-frame).
  const Result limited = RunSkysweep(RunArgs(tmp, "out"), "ulimit -f 16;");
  EXPECT_EQ(limited.code, 1);
  EXPECT_EQ(limited.ErrorLines(), 1) << limited.err;
  EXPECT_THAT(limited.err, HasSubstr("cannot write (File too large)"));
  const auto partial = DepthMaps(tmp.path() / "out");
  EXPECT_GT(partial.size(), 2u);
  EXPECT_LT(partial.size(), 20u);
  for (const auto& [folder, bytes] : partial) EXPECT_EQ(bytes, reference.at(folder)) << folder;
  for (const auto& e : fs::recursive_directory_iterator(tmp.path() / "out")) {
    EXPECT_EQ(e.path().filename().string().find(".tmp"), std::string::npos) << e.path();
  }
  const Result resumed = RunSkysweep(RunArgs(tmp, "out") + " --resume");
  EXPECT_EQ(resumed.code, 0) << resumed.err;
  // The key-frames the journal recorded are kept: all folders in place, or all but the last
  // when the limit struck between its folder and its journal line (that one is redone).
  const std::size_t at = resumed.out.find(" key-frames finished before the resume");
  ASSERT_NE(at, std::string::npos) << resumed.out;
  const std::size_t kept = std::stoul(resumed.out.substr(resumed.out.rfind('(', at) + 1));
  EXPECT_TRUE(kept == partial.size() || kept + 1 == partial.size()) << kept;
  EXPECT_EQ(DepthMaps(tmp.path() / "out"), reference);
  // A resume with other options is refused, naming the option.
  const Result other = RunSkysweep(RunArgs(tmp, "out") + " --resume --key-every 2");
  EXPECT_EQ(other.code, 1);
  EXPECT_EQ(other.ErrLines(), 1) << other.err;
  EXPECT_THAT(other.err,
              HasSubstr("--key-every is 2 but was 1 in the interrupted run: cannot resume"));
  // A field that no flag sets as such (--no-refine inverts it) keeps the library's name.
  const Result inverted = RunSkysweep(RunArgs(tmp, "out") + " --resume --no-refine");
  EXPECT_EQ(inverted.code, 1);
  EXPECT_EQ(inverted.ErrLines(), 1) << inverted.err;
  EXPECT_THAT(
      inverted.err,
      HasSubstr("depth.refine is false but was true in the interrupted run: cannot resume"));
}

// The coarse-to-fine sweep is the default (--coarse-to-fine says so explicitly); --exact-sweep
// matches every plane at full resolution and gives other depth maps.
TEST(CliTest, ExactSweepFlagTurnsTheDefaultCoarseToFineSweepOff) {
  TempDir tmp;
  const Result synth = RunSkysweep(
      "synth flight --seed 3 --frames 5 --width 384 --height 216 "
      "--out '" +
      tmp / "f" + "'");
  ASSERT_EQ(synth.code, 0) << synth.err;
  // 192x108 coarse pass, 64 planes: above coarse_min_size and band_planes.
  auto run = [&](const std::string& out, const std::string& flags) {
    const Result r = RunSkysweep(
        "run --sparse '" + tmp / "f/sparse" + "' --images '" + tmp / "f/images" + "' --out '" +
        tmp / out + "' --full --scale 1 --planes 64 --outputs depth --no-report " + flags);
    EXPECT_EQ(r.code, 0) << r.err;
    return DepthMaps(tmp.path() / out);
  };
  const auto by_default = run("default", "");
  ASSERT_EQ(by_default.size(), 1u);
  EXPECT_EQ(run("c2f", "--coarse-to-fine"), by_default);
  const auto exact = run("exact", "--exact-sweep");
  ASSERT_EQ(exact.size(), 1u);
  EXPECT_NE(exact.begin()->second, by_default.begin()->second);
}

// One writer per output folder; a killed writer leaves no stale lock.
TEST(CliTest, SecondRunIntoTheSameFolderIsRefusedWhileTheFirstLives) {
  TempDir tmp;
  MakeFlight(tmp);
  // A run that waits for frame names on standard input (a FIFO this test keeps open) holds the
  // folder until it is killed.
  const std::string fifo = tmp / "names";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const int keep_open = ::open(fifo.c_str(), O_RDWR);
  ASSERT_GE(keep_open, 0);
  const std::string pid_file = tmp / "pid";
  const std::string cmd = "'" + std::string(SKYSWEEP_BINARY) + "' " + RunArgs(tmp, "out") +
                          " --follow stdin < '" + fifo + "' > /dev/null 2>&1 & echo $! > '" +
                          pid_file + "'";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  const fs::path lock = tmp.path() / "out/.skysweep/lock";
  for (int i = 0; i < 400 && !(fs::exists(lock) && fs::file_size(lock) > 0); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(25));
  }
  const std::string pid = Slurp(pid_file).substr(0, Slurp(pid_file).find('\n'));
  const Result second = RunSkysweep(RunArgs(tmp, "out"));
  EXPECT_EQ(second.code, 1);
  EXPECT_EQ(second.ErrLines(), 1) << second.err;
  EXPECT_THAT(second.err,
              HasSubstr("another skysweep run (pid " + pid + ") is writing into this folder"));
  ASSERT_EQ(::kill(std::stoi(pid), SIGKILL), 0);
  for (int i = 0; i < 400 && ::kill(std::stoi(pid), 0) == 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(25));
  }
  ::close(keep_open);
  const Result third = RunSkysweep(RunArgs(tmp, "out"));
  EXPECT_EQ(third.code, 0) << third.err;
}

}  // namespace
