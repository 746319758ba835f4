// Depth accuracy against ground truth, with the peer in the same run (figures of docs/depth.md):
//  * Tsukuba 5 views (../shared/data/tsukuba-5view, ref col3, 128 planes, scale 1): bad-0.5 and
//    bad-1 in pixels of the widest pair's (col3-col5) disparity, 10-px border and unknown GT
//    excluded, missing = bad; OpenCV StereoSGBM MODE_HH on col3-col5 (32 disparities, block 5)
//    on the same pixels; and bad-1 of the most confident 50 % of our pixels.
//  * Synthetic flight (skysweep::synth, 960x540, seed 7, frames 0..4, ref 2, scale 1, 128 planes,
//    ground-truth building boxes as RoIs): building pixels (instance mask eroded 2 px) within
//    0.5 % / 1 % relative depth error, missing = bad; depth ranges from "sparse points" (ground
//    truth surface points every 24 px, as the synthetic COLMAP model has), per-RoI plane sweeps
//    off and on; and within-1 % of the most confident 50 % of building pixels.
//  * (--coarse-check) the coarse-to-fine sweep against the exact sweep where the coarse pass is
//    weakest: the rendered two-plane scene of depth_engine_test at 640x480, matched at scale 0.5
//    (fine texture; share of pixels within one plane step of the ground truth, 10-px border
//    excluded) and Herz-Jesu
//    (0003 with 0001, 0002, 0004, 0005, cropped to 16:9 and resized to 960x540 as make bench
//    does, 2.5-25 m; share of the pixels with a depth in both whose plane is within one of the
//    exact sweep's).
//  * Whether the confidence ranks the errors: the sparsification AUC (mean error rate of the
//    most confident 5 %, 10 %, ..., 100 % of the pixels) against the oracle's (ranked by the
//    error) and an uninformative ranking's (the overall rate), on both.
// Usage: depth_accuracy_eval   (prints one line per figure)
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <iterator>
#include <nlohmann/json.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>
#include <string>
#include <vector>

#include "depth_test_scene.h"
#include "herzjesu_test_data.h"
#include "skysweep/core/timer.h"
#include "skysweep/depth/depth_engine.h"
#include "skysweep/synth/synth.h"
#include "tsukuba_test_data.h"

namespace {

using namespace skysweep;

// --options JSON: depth options applied on top of every configuration (e.g. the sweep).
nlohmann::json& ExtraOptions() {
  static nlohmann::json extra = nlohmann::json::object();
  return extra;
}

// --flight-seeds / --flight-scale: the synthetic flights rendered (seed 7 is the one the defaults
// were chosen on; others are held out) and their processing scale.
struct FlightSetup {
  std::vector<std::uint64_t> seeds{7};
  double scale = 1.0;
};
FlightSetup& FlightSettings() {
  static FlightSetup setup;
  return setup;
}

// Sampling of the matching images (depth_options.h): nearest, bilinear costs, 2x upsampling; or
// (--presets) the named depth presets (DepthQuality), which also set the plane count.
struct Sampling {
  const char* name;
  bool bilinear;
  int upsampling;
  std::optional<depth::DepthQuality> quality;
  void Apply(depth::DepthOptions* o) const {
    if (quality) {
      depth::ApplyQuality(*quality, o);
    } else {
      o->bilinear_sampling = bilinear;
      o->matching_upsampling = upsampling;
    }
    depth::from_json(ExtraOptions(), *o);
  }
};
const Sampling kSamplings[] = {
    {"nearest", false, 1, {}}, {"bilinear", true, 1, {}}, {"upsampled2x", false, 2, {}}};
const Sampling kPresets[] = {{"fast", false, 1, depth::DepthQuality::kFast},
                             {"balanced", false, 1, depth::DepthQuality::kBalanced},
                             {"accurate", false, 1, depth::DepthQuality::kAccurate}};

// ---- Tsukuba (views, options and peer: src/depth/tsukuba_test_data.h) -------------------------

// Sparsification of an error by confidence: keep the most confident f of the pixels, f = 5 %,
// 10 %, ..., 100 %, and average the error rate of what is kept (the area under that curve; lower
// is better). The oracle ranks by the error itself; an uninformative confidence gives the overall
// error rate.
struct Sparsification {
  double auc = 0, oracle_auc = 0;
};

Sparsification SparsificationAuc(std::vector<std::pair<float, bool>> ranked) {
  Sparsification s;
  if (ranked.empty()) return s;
  std::stable_sort(ranked.begin(), ranked.end(),
                   [](const auto& a, const auto& b) { return a.first > b.first; });
  std::vector<char> oracle;
  for (const auto& r : ranked) oracle.push_back(r.second ? 1 : 0);
  std::sort(oracle.begin(), oracle.end());  // good (0) first
  constexpr int kSteps = 20;
  for (int k = 1; k <= kSteps; ++k) {
    const std::size_t n = std::max<std::size_t>(1, ranked.size() * k / kSteps);
    long long bad = 0, oracle_bad = 0;
    for (std::size_t i = 0; i < n; ++i) {
      bad += ranked[i].second;
      oracle_bad += oracle[i];
    }
    s.auc += static_cast<double>(bad) / n / kSteps;
    s.oracle_auc += static_cast<double>(oracle_bad) / n / kSteps;
  }
  return s;
}

struct BadRates {
  double bad05 = 0, bad1 = 0, bad1_confident_half = -1;
  Sparsification bad1_by_confidence;
};

// Bad rates of a widest-pair disparity map (<= 0 = missing) against GT (2 * gray / 16); with a
// confidence map also bad-1 of the most confident half of the evaluated pixels.
BadRates TsukubaBad(const cv::Mat& disp2, const cv::Mat& gt, const ImageF32* confidence) {
  long long total = 0, b05 = 0, b1 = 0;
  std::vector<std::pair<float, bool>> ranked;  // (confidence, bad-1)
  depth::testing::ForEachTsukubaEvaluatedPixel(gt, [&](int x, int y, double gt_disparity) {
    ++total;
    const float d = disp2.at<float>(y, x);
    const double e = d > 0 ? std::abs(d - gt_disparity) : 1e9;
    b05 += e > 0.5;
    b1 += e > 1.0;
    if (confidence) ranked.emplace_back(d > 0 ? (*confidence)(x, y) : -1.0f, e > 1.0);
  });
  BadRates r;
  r.bad05 = static_cast<double>(b05) / total;
  r.bad1 = static_cast<double>(b1) / total;
  if (confidence) {
    std::stable_sort(ranked.begin(), ranked.end(),
                     [](const auto& a, const auto& b) { return a.first > b.first; });
    const std::size_t half = ranked.size() / 2;
    long long bad = 0;
    for (std::size_t i = 0; i < half; ++i) bad += ranked[i].second;
    r.bad1_confident_half = static_cast<double>(bad) / half;
    r.bad1_by_confidence = SparsificationAuc(ranked);
  }
  return r;
}

void EvalTsukuba(const Sampling& sampling) {
  if (!std::filesystem::exists(depth::testing::TsukubaGroundTruthPath())) {
    std::printf("tsukuba: shared data %s is absent, skipped\n",
                depth::testing::TsukubaDir().c_str());
    return;
  }
  const cv::Mat gt = cv::imread(depth::testing::TsukubaGroundTruthPath(), cv::IMREAD_GRAYSCALE);
  const depth::testing::OwnedBundle b = depth::testing::TsukubaBundle();
  depth::DepthOptions o = depth::testing::TsukubaOptions();  // as depth_tsukuba_test
  sampling.Apply(&o);
  Timer timer;
  const depth::DepthResult r = depth::EstimateDepth(b.bundle, {}, o);
  const double ms = timer.ElapsedMs();
  const cv::Mat ours = depth::testing::TsukubaWidestPairDisparity(r.depth);
  const cv::Mat peer = depth::testing::TsukubaStereoSgbmDisparity();
  const BadRates a = TsukubaBad(ours, gt, &r.confidence);
  const BadRates p = TsukubaBad(peer, gt, nullptr);
  std::printf(
      "tsukuba (col3-col5 disparity px, missing = bad), sampling %s (%d planes, %.0f ms "
      "one-shot):\n",
      sampling.name, o.TotalPlanes(), ms);
  std::printf("  bad-0.5  skysweep %.4f  StereoSGBM MODE_HH %.4f  ratio %.2f  [target < 1]\n",
              a.bad05, p.bad05, a.bad05 / p.bad05);
  std::printf("  bad-1    skysweep %.4f  StereoSGBM MODE_HH %.4f  ratio %.2f  [target <= 0.75]\n",
              a.bad1, p.bad1, a.bad1 / p.bad1);
  std::printf("  bad-1 of the most confident 50 %% of skysweep's pixels: %.4f (all: %.4f)\n",
              a.bad1_confident_half, a.bad1);
  std::printf(
      "  bad-1 sparsification AUC by confidence %.4f (oracle %.4f, uninformative = bad-1 %.4f)\n",
      a.bad1_by_confidence.auc, a.bad1_by_confidence.oracle_auc, a.bad1);
}

// ---- Synthetic flight -------------------------------------------------------------------------
struct Flight {
  std::vector<synth::RenderedFrame> frames;
  Bundle bundle;
  std::vector<Roi> rois;
  std::vector<Eigen::Vector3d> points;  // "sparse points" of the reference
  ImageU8 building;                     // 1 = building pixel of a box, eroded 2 px
};

Flight MakeFlight(std::uint64_t seed) {
  Flight f;
  synth::FlightOptions o;
  o.frames = 5;
  o.width = 960;
  o.height = 540;
  f.frames = synth::RenderFlight(o, seed);
  const synth::RenderedFrame& ref = f.frames[2];
  f.bundle = synth::FrameBundle(f.frames, 2);
  for (int y = 12; y < ref.depth.height(); y += 24)
    for (int x = 12; x < ref.depth.width(); x += 24)
      if (ref.depth(x, y) > 0)
        f.points.push_back(ref.camera.BackProject(Vector2d(x + 0.5, y + 0.5), ref.depth(x, y)));
  std::vector<int> ids;
  for (const synth::BuildingBox& b : ref.boxes) {
    if (b.ignore) continue;
    f.rois.push_back(Roi{double(b.x0), double(b.y0), double(b.x1), double(b.y1), 1, "building"});
    ids.push_back(b.instance);
  }
  const int w = ref.depth.width(), h = ref.depth.height();
  f.building = ImageU8(w, h);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const int id = ref.instance_mask(x, y);
      bool keep =
          id != 0 && std::find(ids.begin(), ids.end(), id) != ids.end() && ref.depth(x, y) > 0;
      for (int dy = -2; dy <= 2 && keep; ++dy)
        for (int dx = -2; dx <= 2 && keep; ++dx) {
          const int xx = x + dx, yy = y + dy;
          keep = xx >= 0 && yy >= 0 && xx < w && yy < h && ref.instance_mask(xx, yy) == id;
        }
      f.building(x, y) = keep;
    }
  }
  return f;
}

// full: the whole image as one domain (no RoIs), as `--full` runs it; else the boxes as RoIs,
// with or without their own plane ranges (per_roi).
void EvalFlightRun(const Flight& f, bool full, bool per_roi, const Sampling& sampling) {
  const synth::RenderedFrame& ref = f.frames[2];
  depth::DepthOptions o;
  o.scale = FlightSettings().scale;
  const depth::DepthRange range = depth::DepthRangeFromPoints(ref.camera, f.points);
  o.min_depth = range.min_depth;
  o.max_depth = range.max_depth;
  o.per_roi_planes = per_roi;
  sampling.Apply(&o);
  const std::vector<Roi> rois = full ? std::vector<Roi>{} : f.rois;
  const std::vector<depth::DepthRange> roi_ranges =
      depth::RoiDepthRangesFromPoints(ref.camera, rois, f.points);
  Timer timer;
  const depth::DepthResult r = depth::EstimateDepth(f.bundle, rois, o, roi_ranges);
  const double ms = timer.ElapsedMs();
  long long n = 0, w05 = 0, w1 = 0;
  std::vector<std::pair<float, bool>> ranked;
  std::vector<double> rel;
  // The result is at the processing scale: each of its pixels is scored against the ground-truth
  // pixel under its centre.
  const double to_full = double(ref.depth.width()) / r.depth.width();
  for (int y = 0; y < r.depth.height(); ++y) {
    for (int x = 0; x < r.depth.width(); ++x) {
      const int gx = std::min(int((x + 0.5) * to_full), ref.depth.width() - 1);
      const int gy = std::min(int((y + 0.5) * to_full), ref.depth.height() - 1);
      if (!f.building(gx, gy)) continue;
      ++n;
      const double g = ref.depth(gx, gy), z = r.depth(x, y);
      const double e = z > 0 ? std::abs(z - g) / g : 1e9;
      w05 += e <= 0.005;
      w1 += e <= 0.01;
      rel.push_back(e);
      ranked.emplace_back(z > 0 ? r.confidence(x, y) : -1.0f, e <= 0.01);
    }
  }
  std::nth_element(rel.begin(), rel.begin() + rel.size() / 2, rel.end());
  std::stable_sort(ranked.begin(), ranked.end(),
                   [](const auto& a, const auto& b) { return a.first > b.first; });
  long long good_half = 0;
  for (std::size_t i = 0; i < ranked.size() / 2; ++i) good_half += ranked[i].second;
  int own = 0;
  double mean_step = 0;
  for (const depth::RoiSweep& s : r.roi_sweeps) {
    own += s.own_range;
    mean_step += s.inverse_depth_step / r.roi_sweeps.size();
  }
  std::printf(
      "  %-19s sampling %-11s  within 0.5 %% %.3f [target >= 0.85]  within 1 %% %.3f "
      "[target >= "
      "0.95]  median rel. error %.4f  (%lld building px, %d/%zu RoIs with their own range, mean "
      "inverse-depth step %.3g 1/m; image step %.3g;%s %.0f ms one-shot)\n",
      full      ? "full image"
      : per_roi ? "RoIs, own planes"
                : "RoIs",
      sampling.name, double(w05) / n, double(w1) / n, rel[rel.size() / 2], n, own,
      r.roi_sweeps.size(), mean_step, (1 / o.min_depth - 1 / o.max_depth) / (o.TotalPlanes() - 1),
      !full && r.matched_whole_image ? " the whole image matched (cheaper);" : "", ms);
  std::printf(
      "                      within 1 %% of the most confident 50 %% of building px: %.3f\n",
      double(good_half) / (ranked.size() / 2));
  std::vector<std::pair<float, bool>> errors;  // (confidence, outside 1 %)
  for (const auto& [confidence, good] : ranked) errors.emplace_back(confidence, !good);
  const Sparsification sp = SparsificationAuc(errors);
  std::printf(
      "                      outside-1 %% sparsification AUC by confidence %.4f (oracle %.4f, "
      "uninformative %.4f)\n",
      sp.auc, sp.oracle_auc, 1.0 - double(w1) / n);
}

void EvalFlight(const Sampling* samplings, std::size_t count) {
  for (const std::uint64_t seed : FlightSettings().seeds) {
    const Flight f = MakeFlight(seed);
    std::printf("synthetic flight 960x540 seed %llu, ref frame 2, GT boxes (%zu), scale %g:\n",
                static_cast<unsigned long long>(seed), f.rois.size(), FlightSettings().scale);
    for (std::size_t i = 0; i < count; ++i) {
      EvalFlightRun(f, true, false, samplings[i]);
      EvalFlightRun(f, false, false, samplings[i]);
      EvalFlightRun(f, false, true, samplings[i]);
    }
  }
}

// ---- Coarse-pass checks ------------------------------------------------------------------------

// The options of `sampling` with the coarse-to-fine sweep on or off.
depth::DepthOptions SweepOptions(const Sampling& sampling, bool coarse_to_fine,
                                 depth::DepthOptions o) {
  sampling.Apply(&o);
  o.coarse_to_fine = coarse_to_fine;
  return o;
}

// The scene at `f` px focal length, rendered at 640x480 and matched at scale 0.5: f 800 is the
// engine test's camera at 320x240 (texture cells of ~3 px there), f 400 a wider view of the same
// scene whose texture is twice as fine (~1.4 px: at the coarse level below a pixel).
void EvalFineTexture(const Sampling& sampling, double f) {
  depth::testing::SceneSpec spec;
  spec.width = 640;
  spec.height = 480;
  spec.f = f;
  const depth::testing::OwnedBundle scene = depth::testing::RenderBundle(spec);
  depth::DepthOptions base;
  base.min_depth = 6.0;
  base.max_depth = 14.0;
  base.scale = 0.5;
  double within[2] = {0, 0}, bias[2] = {0, 0};
  for (const bool c2f : {false, true}) {
    const depth::DepthOptions o = SweepOptions(sampling, c2f, base);
    const depth::DepthResult r = depth::EstimateDepth(scene.bundle, {}, o);
    const ImageF32 gt = depth::testing::GroundTruth(spec, r.camera);
    const double step = (1.0 / o.min_depth - 1.0 / o.max_depth) / (o.TotalPlanes() - 1);
    long long good = 0, total = 0;
    std::vector<double> signed_steps;  // (1 / depth - 1 / truth) / step: > 0 = too near
    for (int y = 10; y < gt.height() - 10; ++y)
      for (int x = 10; x < gt.width() - 10; ++x) {
        ++total;
        const float e = r.depth(x, y);
        good += e > 0 && std::abs(1.0 / e - 1.0 / gt(x, y)) <= step;
        if (e > 0) signed_steps.push_back((1.0 / e - 1.0 / gt(x, y)) / step);
      }
    within[c2f] = double(good) / total;
    if (!signed_steps.empty()) {
      std::nth_element(signed_steps.begin(), signed_steps.begin() + signed_steps.size() / 2,
                       signed_steps.end());
      bias[c2f] = signed_steps[signed_steps.size() / 2];
    }
  }
  std::printf(
      "two-plane scene 640x480 (f %.0f) at scale 0.5, %s: within one plane step of the ground "
      "truth: exact %.4f, coarse-to-fine %.4f; bad %.4f vs %.4f = %+.0f %% [target <= +5 %%]; "
      "median signed error %+.2f / %+.2f plane steps (> 0: too near)\n",
      f, sampling.name, within[0], within[1], 1 - within[0], 1 - within[1],
      100 * ((1 - within[1]) / std::max(1e-9, 1 - within[0]) - 1), bias[0], bias[1]);
}

void EvalHerzJesu(const Sampling& sampling) {
  if (!depth::testing::HerzJesuAvailable()) {
    std::printf("herz-jesu: shared data %s is absent, skipped\n",
                depth::testing::HerzJesuDir().c_str());
    return;
  }
  const depth::testing::OwnedBundle scene = depth::testing::HerzJesuBundle();
  const Bundle& b = scene.bundle;
  depth::DepthOptions base;
  base.min_depth = 2.5;
  base.max_depth = 25.0;
  base.scale = 1.0;
  const depth::DepthResult exact = depth::EstimateDepth(b, {}, SweepOptions(sampling, false, base));
  const depth::DepthResult c2f = depth::EstimateDepth(b, {}, SweepOptions(sampling, true, base));
  long long same = 0, total = 0;
  for (int y = 0; y < exact.depth.height(); ++y)
    for (int x = 0; x < exact.depth.width(); ++x) {
      if (!(exact.depth(x, y) > 0) || !(c2f.depth(x, y) > 0)) continue;
      ++total;
      same += std::abs(exact.plane_index(x, y) - c2f.plane_index(x, y)) <= 1.0f;
    }
  std::printf(
      "herz-jesu 960x540, %s: coarse-to-fine plane within one of the exact sweep's on %.4f of "
      "%lld pixels [target >= 0.97]\n",
      sampling.name, double(same) / std::max(1LL, total), total);
}

}  // namespace

// depth_accuracy_eval            the three samplings of the matching images
// depth_accuracy_eval --presets  the depth presets fast, balanced, accurate (DepthQuality)
// ... --options JSON             depth options set on top, e.g. '{"coarse_to_fine": false}'
// ... --flight-seeds 7,31,57     the synthetic flights (default 7; other seeds are held out)
// ... --flight-scale 0.5         their processing scale (default 1; the CLI's default is 0.5)
// ... --flights-only             no Tsukuba
// ... --coarse-check             only the coarse-pass checks (fine texture, Herz-Jesu)
int main(int argc, char** argv) {
  bool presets = false, tsukuba = true, coarse_check = false;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--presets") == 0) {
      presets = true;
    } else if (std::strcmp(argv[i], "--options") == 0 && i + 1 < argc) {
      ExtraOptions() = nlohmann::json::parse(argv[++i]);
    } else if (std::strcmp(argv[i], "--flight-seeds") == 0 && i + 1 < argc) {
      FlightSettings().seeds.clear();
      for (char* p = argv[++i]; *p;) {
        FlightSettings().seeds.push_back(std::strtoull(p, &p, 10));
        if (*p == ',') ++p;
      }
    } else if (std::strcmp(argv[i], "--flight-scale") == 0 && i + 1 < argc) {
      FlightSettings().scale = std::atof(argv[++i]);
    } else if (std::strcmp(argv[i], "--flights-only") == 0) {
      tsukuba = false;
    } else if (std::strcmp(argv[i], "--coarse-check") == 0) {
      coarse_check = true;
    } else {
      std::fprintf(stderr,
                   "usage: depth_accuracy_eval [--presets] [--options JSON] [--flight-seeds "
                   "LIST] [--flight-scale S] [--flights-only] [--coarse-check]\n");
      return 2;
    }
  }
  const Sampling* samplings = presets ? kPresets : kSamplings;
  const std::size_t count = presets ? std::size(kPresets) : std::size(kSamplings);
  if (coarse_check) {
    for (const double f : {800.0, 400.0})
      for (std::size_t i = 0; i < count; ++i) EvalFineTexture(samplings[i], f);
    for (std::size_t i = 0; i < count; ++i) EvalHerzJesu(samplings[i]);
    return 0;
  }
  for (std::size_t i = 0; tsukuba && i < count; ++i) EvalTsukuba(samplings[i]);
  EvalFlight(samplings, count);
  return 0;
}
