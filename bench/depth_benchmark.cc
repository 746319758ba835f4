// End-to-end benchmark of the depth engine at 960x540, 128 planes, 5 views: full image
// (coarse-to-fine sweep, the default, and the exact sweep), selective with RoIs covering 10%, 25%
// and 50% (default sweep), and in the same run, in a
// child process with a fresh heap, on the same reference image OpenCV StereoSGBM MODE_HH and
// MODE_SGBM with 128 disparities (the peer). Prints the median time per stage, total, first runs,
// Mpixel-planes/s, peak RSS and the ratios against the targets.
// Input: Herz-Jesu (../shared/data/herzjesu-p8) 0001..0005, centre-cropped to 16:9 and resized to
// 960x540. The peer runs on the (unrectified) pair 0003/0004 - only its time is compared.
#include <benchmark/benchmark.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "herzjesu_test_data.h"
#include "opencv_image.h"
#include "skysweep/core/allocator.h"
#include "skysweep/core/parallel.h"
#include "skysweep/depth/depth_engine.h"

namespace {

using namespace skysweep;

constexpr int kWidth = 960, kHeight = 540, kPlanes = 128;
const std::string kDir = depth::testing::HerzJesuDir();

struct Results {
  std::map<std::string, double> median_ms;
  std::map<std::string, double> rss_mb;
};
Results& GetResults() {
  static Results r;
  return r;
}

double PeakRssMb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_maxrss / 1024.0;
}

double Median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.empty() ? 0.0 : v[(v.size() - 1) / 2];
}

const Bundle* GetBundle() {
  static std::unique_ptr<depth::testing::OwnedBundle> scene = [] {
    std::unique_ptr<depth::testing::OwnedBundle> b;
    if (depth::testing::HerzJesuAvailable()) {
      b = std::make_unique<depth::testing::OwnedBundle>(
          depth::testing::HerzJesuBundle(kWidth, kHeight));
    }
    return b;
  }();
  return scene ? &scene->bundle : nullptr;
}

// Building-like boxes of 240x270 px (12.5% each): 2 for ~25%, 4 for ~50%; one 216x240 box for
// 10%. num_boxes 0 = the full image, -1 = the 10% box.
std::vector<Roi> Boxes(int n) {
  if (n < 0) return {Roi{60, 40, 276, 280, 1, "building"}};
  const Roi all[4] = {{60, 40, 300, 310, 1, "building"},
                      {620, 200, 860, 470, 1, "building"},
                      {330, 250, 570, 520, 1, "building"},
                      {700, 0, 940, 270, 1, "building"}};
  return std::vector<Roi>(all, all + n);
}

// Share of the box pixels whose selective plane index is within one plane of the full run's.
double AgreementWithFull(const depth::DepthResult& sel, const depth::DepthResult& full,
                         const std::vector<Roi>& rois) {
  long long n = 0, agree = 0;
  for (const Roi& r : rois) {
    const PixelRect p = r.CoveredPixels(kWidth, kHeight);
    for (int y = p.y0; y < p.y1; ++y)
      for (int x = p.x0; x < p.x1; ++x) {
        ++n;
        agree += std::abs(sel.plane_index(x, y) - full.plane_index(x, y)) <= 1.0f;
      }
  }
  return n ? static_cast<double>(agree) / n : 0.0;
}

void BM_Depth(benchmark::State& state, const std::string& label, int num_boxes, int upsampling,
              bool coarse_to_fine) {
  const Bundle* bundle = GetBundle();
  if (bundle == nullptr) {
    state.SkipWithError(("shared data " + kDir + " is absent").c_str());
    return;
  }
  depth::DepthOptions o;
  o.scale = 1.0;
  o.min_depth = 2.5;
  o.max_depth = 25.0;
  o.plane_sets = {depth::PlaneSet{{0, 0, -1}, kPlanes}};
  o.matching_upsampling = upsampling;
  o.coarse_to_fine = coarse_to_fine;
  auto engine = depth::DepthEngine::Create(o);
  const std::vector<Roi> rois = Boxes(num_boxes);
  // The first run of a fresh engine is what a one-shot `skysweep depth` pays: it sizes the
  // scratch buffers (and faults their pages in). Timed separately from the steady state.
  Timer first_timer;
  const depth::DepthResult first = engine->Run(*bundle, rois);
  const double first_ms = first_timer.ElapsedMs();
  std::map<std::string, std::vector<double>> stages;
  std::vector<double> totals;
  double share = 1.0;
  for (auto _ : state) {
    Timer t;
    const depth::DepthResult r = engine->Run(*bundle, rois);
    totals.push_back(t.ElapsedMs());
    for (const auto& [name, ms] : r.timings.stages) stages[name].push_back(ms);
    share = r.roi_area_share;
    benchmark::DoNotOptimize(r.depth.data());
  }
  const double total = Median(totals);
  for (const auto& [name, v] : stages) state.counters[name + "_ms"] = Median(v);
  state.counters["total_ms"] = total;
  state.counters["first_run_ms"] = first_ms;
  for (const auto& [name, ms] : first.timings.stages) state.counters["first_" + name + "_ms"] = ms;
  state.counters["roi_share"] = share;
  state.counters["Mpx_planes_per_s"] =
      kWidth * kHeight * static_cast<double>(kPlanes) / total / 1e3;
  state.counters["peak_rss_MB"] = PeakRssMb();
  GetResults().median_ms[label] = total;
  GetResults().median_ms[label + "_first"] = first_ms;
  GetResults().median_ms[label + "_share"] = share;
  if (!rois.empty()) {
    const depth::DepthResult sel = engine->Run(*bundle, rois);
    const depth::DepthResult full = engine->Run(*bundle, {});
    GetResults().median_ms[label + "_agree"] = AgreementWithFull(sel, full, rois);
  }
  GetResults().rss_mb[label] = PeakRssMb();
}

void BM_StereoSgbm(benchmark::State& state, const std::string& label, int mode) {
  const Bundle* bundle = GetBundle();
  if (bundle == nullptr) {
    state.SkipWithError(("shared data " + kDir + " is absent").c_str());
    return;
  }
  const cv::Mat left = AsMat(bundle->reference.image).clone();
  const cv::Mat right = AsMat(bundle->matching[2].image).clone();
  const int block = mode == cv::StereoSGBM::MODE_HH ? 3 : 5, cn = 3;
  cv::Ptr<cv::StereoSGBM> sgbm = cv::StereoSGBM::create(
      0, kPlanes, block, 8 * cn * block * block, 32 * cn * block * block, -1, 0, 0, 0, 0, mode);
  cv::Mat disp;
  Timer first_timer;
  sgbm->compute(left, right, disp);  // a fresh matcher's first call: the peer's one-shot time
  GetResults().median_ms[label + "_first"] = first_timer.ElapsedMs();
  std::vector<double> totals;
  for (auto _ : state) {
    Timer t;
    sgbm->compute(left, right, disp);
    totals.push_back(t.ElapsedMs());
    benchmark::DoNotOptimize(disp.data);
  }
  state.counters["total_ms"] = Median(totals);
  state.counters["Mpx_disp_per_s"] =
      kWidth * kHeight * static_cast<double>(kPlanes) / Median(totals) / 1e3;
  state.counters["peak_rss_MB"] = PeakRssMb();
  GetResults().median_ms[label] = Median(totals);
}

void RegisterPeerBenchmarks() {
  benchmark::RegisterBenchmark("peer/StereoSGBM_MODE_HH", BM_StereoSgbm, std::string("hh"),
                               static_cast<int>(cv::StereoSGBM::MODE_HH))
      ->Unit(benchmark::kMillisecond)
      ->Iterations(3)
      ->UseRealTime();
  benchmark::RegisterBenchmark("peer/StereoSGBM_MODE_SGBM", BM_StereoSgbm, std::string("sgbm"),
                               static_cast<int>(cv::StereoSGBM::MODE_SGBM))
      ->Unit(benchmark::kMillisecond)
      ->Iterations(3)
      ->UseRealTime();
}

// The peer's benchmarks run in a child process with a fresh heap: StereoSGBM MODE_HH is fast only
// when its per-call buffers come from the heap top the 256 MiB top pad leaves (core/allocator.h),
// and whether they can depends on what the process allocated before, so after the engine's runs
// its time varied between 0.2 and 1 s. The child sends its medians back as "label value" lines.
void RunPeerInChild(int argc, char** argv) {
  int fds[2];
  if (pipe(fds) != 0) return;
  std::fflush(stdout);
  const pid_t pid = fork();
  if (pid == 0) {
    close(fds[0]);
    RegisterPeerBenchmarks();
    benchmark::Initialize(&argc, argv);
    benchmark::RunSpecifiedBenchmarks();
    benchmark::Shutdown();
    std::string out;
    for (const auto& [label, ms] : GetResults().median_ms) {
      out += label + " " + std::to_string(ms) + "\n";
    }
    if (write(fds[1], out.data(), out.size()) < 0) _exit(1);
    std::fflush(stdout);
    _exit(0);
  }
  close(fds[1]);
  std::string text;
  char buf[4096];
  for (ssize_t n; (n = read(fds[0], buf, sizeof buf)) > 0;) text.append(buf, n);
  close(fds[0]);
  waitpid(pid, nullptr, 0);
  std::istringstream lines(text);
  std::string label;
  double ms = 0;
  while (lines >> label >> ms) GetResults().median_ms[label] = ms;
}

// The engine's benchmarks, in the order they run.
void RegisterDepthBenchmarks() {
  // The default sweep (coarse-to-fine) and the exact one (--exact-sweep).
  benchmark::RegisterBenchmark("depth/full", BM_Depth, std::string("full"), 0, 1, true)
      ->Unit(benchmark::kMillisecond)
      ->Iterations(5)
      ->UseRealTime();
  benchmark::RegisterBenchmark("depth/full_exact_sweep", BM_Depth, std::string("full_exact"), 0, 1,
                               false)
      ->Unit(benchmark::kMillisecond)
      ->Iterations(5)
      ->UseRealTime();
  benchmark::RegisterBenchmark("depth/selective_10", BM_Depth, std::string("sel10"), -1, 1, true)
      ->Unit(benchmark::kMillisecond)
      ->Iterations(5)
      ->UseRealTime();
  benchmark::RegisterBenchmark("depth/selective_25", BM_Depth, std::string("sel25"), 2, 1, true)
      ->Unit(benchmark::kMillisecond)
      ->Iterations(5)
      ->UseRealTime();
  benchmark::RegisterBenchmark("depth/selective_50", BM_Depth, std::string("sel50"), 4, 1, true)
      ->Unit(benchmark::kMillisecond)
      ->Iterations(5)
      ->UseRealTime();
  // After the RSS-measured runs: its 4x matching Census is larger.
  benchmark::RegisterBenchmark("depth/full_upsampled2x", BM_Depth, std::string("full_up2"), 0, 2,
                               true)
      ->Unit(benchmark::kMillisecond)
      ->Iterations(5)
      ->UseRealTime();
}

// The medians against the peer's and the targets, and the engine's peak RSS.
void PrintSummary() {
  const auto& m = GetResults().median_ms;
  auto get = [&](const std::string& k) {
    auto it = m.find(k);
    return it == m.end() ? 0.0 : it->second;
  };
  const double full = get("full"), hh = get("hh"), sgbm = get("sgbm"), exact = get("full_exact");
  std::printf("\nsummary (%dx%d, %d planes, 5 views, %d threads, simd %s; medians):\n", kWidth,
              kHeight, kPlanes, ResolveNumThreads(0), depth::ActiveSimdLevel());
  // One line pair per sweep: steady state against the peer's, the first run of a fresh engine
  // against its own steady state and the peer's first call.
  auto print_sweep = [&](const char* name, const std::string& label, double steady) {
    std::printf("  %-34s %7.1f ms = %.3f x StereoSGBM MODE_HH (%.1f ms)  [target <= 0.5]\n", name,
                steady, steady / hh, hh);
    std::printf("  %-34s = %.3f x StereoSGBM MODE_SGBM (%.1f ms)\n", "", steady / sgbm, sgbm);
    const double first = get(label + "_first");
    std::printf(
        "  %-34s %7.1f ms = %.3f x steady state  [target <= 1.3], %.3f x MODE_HH's first call "
        "(%.1f ms)  [target <= 0.75]\n",
        "  first run of a fresh engine", first, first / steady, first / get("hh_first"),
        get("hh_first"));
  };
  if (full > 0 && hh > 0) print_sweep("full (coarse-to-fine, the default)", "full", full);
  if (exact > 0 && hh > 0) print_sweep("full, exact sweep (--exact-sweep)", "full_exact", exact);
  if (get("full_up2") > 0 && full > 0) {
    std::printf("  full, matching_upsampling 2: %8.1f ms = %.3f x full\n", get("full_up2"),
                get("full_up2") / full);
  }
  for (const char* s : {"sel10", "sel25", "sel50"}) {
    const double t = get(s), share = get(std::string(s) + "_share");
    if (t > 0 && full > 0) {
      std::printf(
          "  selective %.0f%%  %8.1f ms   = %.3f x full  [target <= share + 0.05 = %.3f]  "
          "plane within 1 of full on %.3f of the box pixels [target >= 0.95]\n",
          100 * share, t, t / full, share + 0.05, get(std::string(s) + "_agree"));
    }
  }
  const auto& rss = GetResults().rss_mb;
  if (rss.count("sel50")) {
    std::printf("  peak RSS of the engine runs: %.1f MB  [target <= 512]\n", rss.at("sel50"));
  }
  std::printf("  paper (Titan X): 510 ms full / 226 ms selective at 960x540, 128 planes\n");
}

}  // namespace

int main(int argc, char** argv) {
  // The program's allocator policy for both sides (core/allocator.h): the peer allocates its
  // buffers per call and is fair only with the same thresholds (SKYSWEEP_MALLOC=system: defaults).
  const AllocatorPolicy policy = skysweep::TuneAllocator();
  if (policy.tuned) {
    std::printf("allocator: tuned (core/allocator.h), heap huge pages %.0f MB, both sides\n",
                policy.heap_huge_page_bytes / 1048576.0);
  } else {
    std::printf("allocator: glibc defaults: %s\n", policy.reason.c_str());
  }
  RunPeerInChild(argc, argv);
  // The engine's runs; peak RSS after them is the engine's own (the peer ran in the child).
  RegisterDepthBenchmarks();
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  PrintSummary();
  return 0;
}
