// End-to-end tests of the depth engine on a rendered two-plane scene: accuracy against the exact
// ground truth, SIMD == scalar engine, thread independence, selective vs full, options JSON.
#include "skysweep/depth/depth_engine.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "depth_test_scene.h"
#include "skysweep/core/error.h"
#include "stages.h"

namespace skysweep::depth {
namespace {

using testing::RenderBundle;
using testing::SceneSpec;

DepthOptions SceneOptions() {
  DepthOptions o;
  o.min_depth = 6.0;
  o.max_depth = 14.0;
  o.plane_sets = {PlaneSet{{0, 0, -1}, 64}};
  return o;
}

double PlaneStep(const DepthOptions& o) {
  return (1.0 / o.min_depth - 1.0 / o.max_depth) / (o.TotalPlanes() - 1);
}

// Share of pixels (border excluded, inside `rect` when given) within `steps` plane steps.
double ShareWithin(const ImageF32& est, const ImageF32& gt, double step, double steps, int border,
                   const PixelRect* rect = nullptr) {
  long long good = 0, total = 0;
  for (int y = border; y < gt.height() - border; ++y) {
    for (int x = border; x < gt.width() - border; ++x) {
      if (rect && (x < rect->x0 || x >= rect->x1 || y < rect->y0 || y >= rect->y1)) continue;
      ++total;
      const float e = est(x, y);
      if (e > 0 && std::abs(1.0 / e - 1.0 / gt(x, y)) <= steps * step) ++good;
    }
  }
  return total ? static_cast<double>(good) / total : 0.0;
}

bool SameImage(const ImageF32& a, const ImageF32& b) {
  if (a.width() != b.width() || a.height() != b.height()) return false;
  for (int y = 0; y < a.height(); ++y)
    for (int x = 0; x < a.width(); ++x)
      if (std::memcmp(&a(x, y), &b(x, y), sizeof(float)) != 0) return false;
  return true;
}

class DepthEngineTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    spec_ = new SceneSpec();
    scene_ = new testing::OwnedBundle(RenderBundle(*spec_));
    bundle_ = &scene_->bundle;
  }
  static void TearDownTestSuite() {
    delete scene_;
    delete spec_;
  }
  // The full-image run of `o` with the SIMD kernels, checked bit-identical to the scalar run
  // (depth and confidence).
  static DepthResult SimdRunEqualToScalar(DepthOptions o) {
    o.use_simd = true;
    DepthResult simd = EstimateDepth(*bundle_, {}, o);
    o.use_simd = false;
    const DepthResult scalar = EstimateDepth(*bundle_, {}, o);
    EXPECT_TRUE(SameImage(simd.depth, scalar.depth));
    EXPECT_TRUE(SameImage(simd.confidence, scalar.confidence));
    return simd;
  }
  // A selective run of `o` on one box agrees with the full run `full` inside it: the plane index
  // within one plane on 95 % of the box's 30x30 pixels at the processing scale (0.5).
  static void ExpectSelectiveAgreesWithFullInBox(const DepthOptions& o, const DepthResult& full) {
    const Roi box{150, 90, 210, 150};
    const DepthResult sel = EstimateDepth(*bundle_, {box}, o);
    long long agree = 0;
    for (int y = 45; y < 75; ++y)
      for (int x = 75; x < 105; ++x)
        agree += std::abs(sel.plane_index(x, y) - full.plane_index(x, y)) <= 1;
    EXPECT_GE(agree, 0.95 * 30 * 30);
  }
  static SceneSpec* spec_;
  static testing::OwnedBundle* scene_;
  static const Bundle* bundle_;
};
SceneSpec* DepthEngineTest::spec_ = nullptr;
testing::OwnedBundle* DepthEngineTest::scene_ = nullptr;
const Bundle* DepthEngineTest::bundle_ = nullptr;

TEST_F(DepthEngineTest, FullImageAccuracy) {
  const DepthOptions o = SceneOptions();
  const DepthResult r = EstimateDepth(*bundle_, {}, o);
  ASSERT_EQ(r.depth.width(), 160);
  ASSERT_EQ(r.depth.height(), 120);
  EXPECT_DOUBLE_EQ(r.camera.fx(), 200.0);
  EXPECT_DOUBLE_EQ(r.roi_area_share, 1.0);
  const ImageF32 gt = testing::GroundTruth(*spec_, r.camera);
  const double within1 = ShareWithin(r.depth, gt, PlaneStep(o), 1.0, 10);
  std::printf("scene: share within 1 plane step = %.4f\n", within1);
  EXPECT_GT(within1, 0.90);
  for (const char* stage : {"census_lsd", "cost", "sgm", "wta", "depth", "median"}) {
    EXPECT_GT(r.timings.Get(stage), 0.0) << stage;
  }
  // Confidence in [0, 1], plane index in range.
  for (int y = 0; y < 120; ++y) {
    for (int x = 0; x < 160; ++x) {
      ASSERT_GE(r.confidence(x, y), 0.0f);
      ASSERT_LE(r.confidence(x, y), 1.0f);
      ASSERT_GE(r.plane_index(x, y), 0.0f);
      ASSERT_LE(r.plane_index(x, y), 63.0f);
    }
  }
}

TEST_F(DepthEngineTest, WithoutRefinementOrMedianStillAccurate) {
  DepthOptions o = SceneOptions();
  o.refine = false;
  o.median = false;
  o.lsd_adaptive_p2 = false;
  const DepthResult r = EstimateDepth(*bundle_, {}, o);
  const ImageF32 gt = testing::GroundTruth(*spec_, r.camera);
  EXPECT_GT(ShareWithin(r.depth, gt, PlaneStep(o), 1.0, 10), 0.85);
  for (int y = 0; y < 120; ++y)
    for (int x = 0; x < 160; ++x) ASSERT_EQ(r.plane_index(x, y), std::floor(r.plane_index(x, y)));
}

TEST_F(DepthEngineTest, SimdEqualsScalarAndThreadIndependent) {
  DepthOptions o = SceneOptions();
  o.num_threads = 1;
  const DepthResult a = EstimateDepth(*bundle_, {}, o);
  o.num_threads = 2;
  auto engine = DepthEngine::Create(o);
  const DepthResult b = engine->Run(*bundle_, {});
  const DepthResult b2 = engine->Run(*bundle_, {});  // reused scratch
  o.use_simd = false;
  const DepthResult c = EstimateDepth(*bundle_, {}, o);
  EXPECT_TRUE(SameImage(a.depth, b.depth));
  EXPECT_TRUE(SameImage(b.depth, b2.depth));
  EXPECT_TRUE(SameImage(a.depth, c.depth));
  EXPECT_TRUE(SameImage(a.plane_index, c.plane_index));
  EXPECT_TRUE(SameImage(a.confidence, c.confidence));
}

// The coarse-to-fine sweep: SIMD == scalar, thread-independent, full and selective; close to the
// exact sweep on this small scene (160x120, coarse 80x60: within 1 plane step on 0.85 of the
// pixels against the exact sweep's 0.99; at 960x540 the two agree closely, docs/depth.md), and
// its scratch well below the exact sweep's.
TEST_F(DepthEngineTest, CoarseToFineIsDeterministicAndCloseToTheExactSweep) {
  const std::vector<Roi> rois = {Roi{100, 50, 250, 180}};
  DepthOptions o = SceneOptions();
  o.coarse_to_fine = true;
  o.coarse_min_size = 0;  // the scene is below the default size
  for (const bool selective : {false, true}) {
    const std::vector<Roi> r = selective ? rois : std::vector<Roi>{};
    o.use_simd = false;
    o.num_threads = 1;
    const DepthResult ref = EstimateDepth(*bundle_, r, o);
    o.use_simd = true;
    for (const int threads : {1, 2}) {
      o.num_threads = threads;
      const DepthResult opt = EstimateDepth(*bundle_, r, o);
      EXPECT_TRUE(SameImage(ref.depth, opt.depth)) << selective << " " << threads;
      EXPECT_TRUE(SameImage(ref.plane_index, opt.plane_index));
      EXPECT_TRUE(SameImage(ref.confidence, opt.confidence));
    }
    EXPECT_GT(ref.timings.Get("coarse"), 0.0);
  }
  o.num_threads = 0;
  auto engine = DepthEngine::Create(o);
  const DepthResult c = engine->Run(*bundle_, {});
  const ImageF32 gt = testing::GroundTruth(*spec_, c.camera);
  const double within1 = ShareWithin(c.depth, gt, PlaneStep(o), 1.0, 10);
  std::printf("scene: coarse-to-fine, share within 1 plane step = %.4f\n", within1);
  EXPECT_GT(within1, 0.80);
  DepthOptions exact = o;
  exact.coarse_to_fine = false;
  auto exact_engine = DepthEngine::Create(exact);
  exact_engine->Run(*bundle_, {});
  EXPECT_LT(engine->ScratchBytes(), exact_engine->ScratchBytes());
}

// Coarse-to-fine with two plane sets (the bands run over the concatenated index space) and
// per-RoI ranges: SIMD == scalar, indices inside the planes, RoI pixels within one plane step of
// the exact sweep on most of the box.
TEST_F(DepthEngineTest, CoarseToFineWithTwoPlaneSetsAndRoiRanges) {
  DepthOptions o = SceneOptions();
  o.plane_sets = {PlaneSet{{0, 0, -1}, 64}, PlaneSet{{0, 0.4, -1}, 32}};
  o.coarse_to_fine = true;
  o.coarse_min_size = 0;
  const std::vector<Roi> rois = {Roi{100, 50, 250, 180}};
  const std::vector<DepthRange> ranges = {DepthRange{7.0, 12.0}};
  o.use_simd = false;
  const DepthResult ref = EstimateDepth(*bundle_, rois, o, ranges);
  o.use_simd = true;
  const DepthResult opt = EstimateDepth(*bundle_, rois, o, ranges);
  EXPECT_TRUE(SameImage(ref.depth, opt.depth));
  EXPECT_TRUE(SameImage(ref.plane_index, opt.plane_index));
  DepthOptions exact = o;
  exact.coarse_to_fine = false;
  const DepthResult e = EstimateDepth(*bundle_, rois, exact, ranges);
  // Depths (the two sets' indices of one depth differ) within one plane step of the exact sweep's.
  const double step = PlaneStep(SceneOptions());
  long long n = 0, close = 0;
  for (int y = 0; y < opt.plane_index.height(); ++y) {
    for (int x = 0; x < opt.plane_index.width(); ++x) {
      const float p = opt.plane_index(x, y);
      if (p < 0) continue;  // outside the RoI
      ASSERT_LE(p, 95.0f);
      if (!(opt.depth(x, y) > 0) || !(e.depth(x, y) > 0)) continue;
      ++n;
      close += std::abs(1 / opt.depth(x, y) - 1 / e.depth(x, y)) <= step;
    }
  }
  ASSERT_GT(n, 0);
  std::printf(
      "scene: coarse-to-fine, two plane sets, RoI: within one plane step of exact on %.3f\n",
      static_cast<double>(close) / n);
  EXPECT_GT(static_cast<double>(close) / n, 0.9);
  // At the default coarse_min_size the scene's coarse image (80x60) is too small: the exact sweep
  // runs.
  o.coarse_min_size = DepthOptions{}.coarse_min_size;
  const DepthResult fallback = EstimateDepth(*bundle_, rois, o, ranges);
  EXPECT_TRUE(SameImage(fallback.depth, e.depth));
  EXPECT_EQ(fallback.timings.Get("coarse"), 0.0);
}

// Coarse-to-fine with RoIs: one coarse pass around the boxes, and the matching views' Census
// only over the footprints of each domain's bands. An engine whose Census buffers hold another
// image's descriptors (an earlier run on the inverted images) gives bit-identical results to a
// fresh engine, so no sample the fine pass reads lies outside the footprints it computed.
TEST_F(DepthEngineTest, CoarseToFineRoisReadOnlyTheCensusTheyCompute) {
  DepthOptions o = SceneOptions();
  o.coarse_min_size = 32;  // the scene's coarse image is 80x60
  const std::vector<Roi> rois = {Roi{40, 30, 120, 100}, Roi{200, 120, 300, 230}};
  const DepthResult fresh = EstimateDepth(*bundle_, rois, o);
  EXPECT_GT(fresh.timings.Get("coarse"), 0.0);
  std::array<ImageU8, 5> inverted;
  Bundle other = *bundle_;
  for (int v = 0; v < 5; ++v) {
    BundleView& view = v == 0 ? other.reference : other.matching[v - 1];
    const ImageView<const std::uint8_t> in = view.image;
    inverted[v].Reset(in.width, in.height, in.channels);
    for (int y = 0; y < in.height; ++y)
      for (int x = 0; x < in.width * in.channels; ++x)
        inverted[v].view().Row(y)[x] = static_cast<std::uint8_t>(255 - in.Row(y)[x]);
    view.image = inverted[v].view();
  }
  auto engine = DepthEngine::Create(o);
  engine->Run(other, {});
  const DepthResult reused = engine->Run(*bundle_, rois);
  EXPECT_TRUE(SameImage(reused.depth, fresh.depth));
  EXPECT_TRUE(SameImage(reused.confidence, fresh.confidence));
  EXPECT_TRUE(SameImage(reused.plane_index, fresh.plane_index));
  // And close to the exact sweep inside the boxes.
  DepthOptions exact = o;
  exact.coarse_to_fine = false;
  const DepthResult e = EstimateDepth(*bundle_, rois, exact);
  long long n = 0, close = 0;
  for (int y = 0; y < fresh.plane_index.height(); ++y)
    for (int x = 0; x < fresh.plane_index.width(); ++x) {
      if (fresh.plane_index(x, y) < 0) continue;
      ++n;
      close += std::abs(fresh.plane_index(x, y) - e.plane_index(x, y)) <= 1.0f;
    }
  ASSERT_GT(n, 0);
  std::printf("scene: coarse-to-fine RoIs within one plane of the exact sweep on %.3f\n",
              static_cast<double>(close) / n);
  EXPECT_GT(static_cast<double>(close) / n, 0.8);
}

// With RoIs the median runs over the boxes' bounding rect only: the same map as the whole image's
// median of the same unfiltered depth.
TEST_F(DepthEngineTest, SelectiveMedianEqualsTheWholeImageMedian) {
  DepthOptions o = SceneOptions();
  const std::vector<Roi> rois = {Roi{40, 30, 120, 100}, Roi{180, 120, 250, 200}};
  const DepthResult filtered = EstimateDepth(*bundle_, rois, o);
  o.median = false;
  const DepthResult raw = EstimateDepth(*bundle_, rois, o);
  ImageF32 whole(raw.depth.width(), raw.depth.height());
  Median3x3Reference(raw.depth.view(), whole.view());
  EXPECT_TRUE(SameImage(filtered.depth, whole));
}

// Determinism: depth, plane index and confidence are bit-identical for 1, 2 and 4 threads and
// for every kernel set this CPU runs (scalar reference, AVX2, AVX-512), full and selective.
TEST_F(DepthEngineTest, BitIdenticalForThreadCountsAndInstructionSets) {
  const std::vector<Roi> rois = {Roi{100, 50, 250, 180}, Roi{200, 120, 300, 230}};
  for (const bool selective : {false, true}) {
    const std::vector<Roi> r = selective ? rois : std::vector<Roi>{};
    DepthOptions o = SceneOptions();
    o.use_simd = false;
    o.num_threads = 1;
    const DepthResult ref = EstimateDepth(*bundle_, r, o);
    o.use_simd = true;
    for (int level = 0; level <= SimdLevel(); ++level) {
      const int previous = SetSimdLevelCap(level);
      for (const int threads : {1, 2, 4}) {
        o.num_threads = threads;
        const DepthResult d = EstimateDepth(*bundle_, r, o);
        const std::string what = "selective " + std::to_string(selective) + " simd level " +
                                 std::to_string(level) + " threads " + std::to_string(threads);
        EXPECT_TRUE(SameImage(ref.depth, d.depth)) << what;
        EXPECT_TRUE(SameImage(ref.plane_index, d.plane_index)) << what;
        EXPECT_TRUE(SameImage(ref.confidence, d.confidence)) << what;
      }
      SetSimdLevelCap(previous);
    }
  }
}

TEST_F(DepthEngineTest, SelectiveAgreesWithFullInsideRois) {
  const DepthOptions o = SceneOptions();
  const DepthResult full = EstimateDepth(*bundle_, {}, o);
  // Two overlapping boxes in INPUT pixels (320x240): around the square and a part of the ground.
  Roi a{100, 50, 250, 180};
  Roi b{200, 120, 300, 230};
  auto sel_engine = DepthEngine::Create(o);
  const DepthResult sel = sel_engine->Run(*bundle_, {a, b});
  const PixelRect ra{50, 25, 125, 90}, rb{100, 60, 150, 115};
  long long inside = 0, agree = 0, covered = 0;
  for (int y = 0; y < 120; ++y) {
    for (int x = 0; x < 160; ++x) {
      const bool in_a = x >= ra.x0 && x < ra.x1 && y >= ra.y0 && y < ra.y1;
      const bool in_b = x >= rb.x0 && x < rb.x1 && y >= rb.y0 && y < rb.y1;
      if (!in_a && !in_b) {
        ASSERT_EQ(sel.depth(x, y), 0.0f);
        ASSERT_EQ(sel.confidence(x, y), 0.0f);
        ASSERT_EQ(sel.plane_index(x, y), -1.0f);
        continue;
      }
      ++covered;
      ++inside;
      const float fi = full.plane_index(x, y), si = sel.plane_index(x, y);
      if (si >= 0 && std::abs(fi - si) <= 1.0f) ++agree;
    }
  }
  EXPECT_NEAR(sel.roi_area_share, static_cast<double>(covered) / (160 * 120), 1e-12);
  const double share = static_cast<double>(agree) / inside;
  std::printf("scene: selective vs full agreement within one plane step = %.4f\n", share);
  EXPECT_GE(share, 0.95);
  // Work and memory scale with the domains, not the image (checked on the scratch size, not on
  // timings). Without margins the two boxes stay separate domains (their bounding box would be
  // 1.31x their union, above the merge slack); the largest is 75x65 of 160x120 pixels, 0.25 of
  // the image. The per-image buffers (gray images, Census descriptors) do not depend on the
  // RoIs: they are measured with a 4x4 box and taken out of the comparison.
  DepthOptions bare = o;
  bare.roi_margin = 0;
  auto bare_engine = DepthEngine::Create(bare);
  bare_engine->Run(*bundle_, {a, b});
  auto tiny_engine = DepthEngine::Create(bare);
  tiny_engine->Run(*bundle_, {Roi{70, 50, 74, 54, 1.0f, "building"}});
  auto full_engine = DepthEngine::Create(o);
  full_engine->Run(*bundle_, {});
  const double fixed = static_cast<double>(tiny_engine->ScratchBytes());
  EXPECT_LT(bare_engine->ScratchBytes() - fixed, 0.3 * (full_engine->ScratchBytes() - fixed));
}

TEST_F(DepthEngineTest, BilinearSamplingSimdEqualsScalarAndIsAccurate) {
  DepthOptions o = SceneOptions();
  o.bilinear_sampling = true;
  const DepthResult simd = SimdRunEqualToScalar(o);
  o.num_threads = 1;
  const DepthResult one_thread = EstimateDepth(*bundle_, {}, o);
  EXPECT_TRUE(SameImage(simd.depth, one_thread.depth));
  const ImageF32 gt = testing::GroundTruth(*spec_, simd.camera);
  const double within1 = ShareWithin(simd.depth, gt, PlaneStep(o), 1.0, 10);
  std::printf("scene: bilinear sampling, share within 1 plane step = %.4f\n", within1);
  EXPECT_GT(within1, 0.90);
  // A selective run with bilinear sampling reads only its Census footprints: same as full inside.
  ExpectSelectiveAgreesWithFullInBox(o, simd);
}

// Median of |1 / est - 1 / gt| inside `rect` (pixels with a depth).
double MedianInverseError(const ImageF32& est, const ImageF32& gt, const PixelRect& rect) {
  std::vector<double> e;
  for (int y = rect.y0; y < rect.y1; ++y)
    for (int x = rect.x0; x < rect.x1; ++x)
      if (est(x, y) > 0) e.push_back(std::abs(1.0 / est(x, y) - 1.0 / gt(x, y)));
  if (e.empty()) return 1e9;
  std::nth_element(e.begin(), e.begin() + e.size() / 2, e.end());
  return e[e.size() / 2];
}

TEST_F(DepthEngineTest, PerRoiPlanesSweepTheRoiRangeWithAFinerStep) {
  // 16 planes: over the image's 6 - 14 m one step is more than half a pixel of disparity, over
  // the RoI's own range a fraction of it.
  DepthOptions o = SceneOptions();
  o.plane_sets[0].num_planes = 16;
  o.roi_fine_step = true;
  // A box on the front square only (input pixels 320x240; the square is at z = 8 m): its own
  // range 7.5 - 8.5 m instead of the image's 6 - 14 m.
  const Roi box{150, 90, 210, 150};
  const PixelRect rect{75, 45, 105, 75};  // the box at processing scale
  const std::vector<DepthRange> ranges = {{7.5, 8.5}};
  const DepthResult image_range = EstimateDepth(*bundle_, {box}, o);
  const DepthResult own = EstimateDepth(*bundle_, {box}, o, ranges);
  ASSERT_EQ(own.roi_sweeps.size(), 1u);
  const RoiSweep& s = own.roi_sweeps[0];
  EXPECT_EQ(s.domain, 0);
  EXPECT_TRUE(s.own_range);
  EXPECT_EQ(s.range.min_depth, 7.5);
  EXPECT_EQ(s.range.max_depth, 8.5);
  EXPECT_EQ(s.num_planes, 16);
  EXPECT_NEAR(s.inverse_depth_step, (1 / 7.5 - 1 / 8.5) / 15, 1e-15);
  EXPECT_LT(s.depth_step_near, s.depth_step_far);
  EXPECT_FALSE(image_range.roi_sweeps[0].own_range);
  EXPECT_NEAR(image_range.roi_sweeps[0].inverse_depth_step, PlaneStep(o), 1e-15);
  // Every depth of the RoI lies in its own range.
  const ImageF32 gt = testing::GroundTruth(*spec_, own.camera);
  for (int y = rect.y0; y < rect.y1; ++y) {
    for (int x = rect.x0; x < rect.x1; ++x) {
      const float z = own.depth(x, y);
      ASSERT_TRUE(z == 0.0f || (z >= 7.5f && z <= 8.5f)) << x << " " << y;
    }
  }
  const double e_image = MedianInverseError(image_range.depth, gt, rect);
  const double e_own = MedianInverseError(own.depth, gt, rect);
  // With bilinear sampling the finer planes pay off.
  o.bilinear_sampling = true;
  const DepthResult own_bilinear = EstimateDepth(*bundle_, {box}, o, ranges);
  const double e_own_bilinear = MedianInverseError(own_bilinear.depth, gt, rect);
  std::printf(
      "scene: median inverse-depth error in the RoI: image range %.3g, own range %.3g, own range "
      "+ bilinear %.3g\n",
      e_image, e_own, e_own_bilinear);
  // Nearest-neighbour sampling limits the accuracy to about 0.1-0.2 px of disparity here (the
  // refined image sweep is already far below its step), so finer planes alone are not more
  // accurate on this scene; they must stay within half an image step.
  EXPECT_LT(e_own, 0.5 * PlaneStep(o));
  EXPECT_LT(e_own_bilinear, 0.25 * e_image);  // measured 0.03x
  o.bilinear_sampling = false;
  // Off: the ranges are ignored, bit for bit.
  DepthOptions off = o;
  off.per_roi_planes = false;
  const DepthResult ignored = EstimateDepth(*bundle_, {box}, off, ranges);
  EXPECT_TRUE(SameImage(ignored.depth, image_range.depth));
  // An empty range stands for the image range.
  const DepthResult fallback = EstimateDepth(*bundle_, {box}, o, {DepthRange{}});
  EXPECT_TRUE(SameImage(fallback.depth, image_range.depth));
  // Wrong count or invalid ranges are input errors.
  EXPECT_THROW(EstimateDepth(*bundle_, {box}, o, {ranges[0], ranges[0]}), InputError);
  EXPECT_THROW(EstimateDepth(*bundle_, {box}, o, {DepthRange{9, 8}}), InputError);
}

// Boxes whose SGM domains would match more cost-volume cells than the whole image (here: four
// boxes over most of it, each sweeping a narrow range of its own with all planes, so its bands
// widen 6x) take the whole image's plan: the full run's winners inside the boxes, nothing
// outside them.
TEST_F(DepthEngineTest, BoxesThatWouldCostMoreThanTheImageMatchTheWholeImage) {
  DepthOptions o = SceneOptions();
  o.coarse_min_size = 32;  // coarse-to-fine on the scene's 80x60 coarse image
  o.roi_fine_step = true;
  const std::vector<Roi> rois = {Roi{10, 10, 150, 110}, Roi{170, 10, 310, 110},
                                 Roi{10, 130, 150, 230}, Roi{170, 130, 310, 230}};
  const std::vector<DepthRange> ranges(4, DepthRange{7.5, 8.5});
  const DepthResult sel = EstimateDepth(*bundle_, rois, o, ranges);
  const DepthResult full = EstimateDepth(*bundle_, {}, o);
  EXPECT_TRUE(sel.matched_whole_image);
  EXPECT_TRUE(full.matched_whole_image);
  ASSERT_EQ(sel.roi_sweeps.size(), 4u);
  for (const RoiSweep& s : sel.roi_sweeps) {
    EXPECT_EQ(s.domain, 0);
    EXPECT_FALSE(s.own_range);
  }
  long long inside = 0;
  for (int y = 0; y < sel.plane_index.height(); ++y) {
    for (int x = 0; x < sel.plane_index.width(); ++x) {
      const bool in_box = std::any_of(rois.begin(), rois.end(), [&](const Roi& r) {
        return 2 * x + 1 > r.x0 && 2 * x + 1 < r.x1 && 2 * y + 1 > r.y0 && 2 * y + 1 < r.y1;
      });
      if (!in_box) {
        ASSERT_EQ(sel.depth(x, y), 0.0f) << x << " " << y;
        continue;
      }
      ++inside;
      ASSERT_EQ(sel.plane_index(x, y), full.plane_index(x, y)) << x << " " << y;
      ASSERT_EQ(sel.confidence(x, y), full.confidence(x, y)) << x << " " << y;
    }
  }
  EXPECT_GT(inside, 0.7 * sel.plane_index.width() * sel.plane_index.height());
  // One small box with the same narrow range keeps its own domain and planes.
  const DepthResult one = EstimateDepth(*bundle_, {Roi{150, 90, 210, 150}}, o, {ranges[0]});
  EXPECT_FALSE(one.matched_whole_image);
  EXPECT_TRUE(one.roi_sweeps[0].own_range);
}

TEST_F(DepthEngineTest, MergedRoisSweepTheUnionOfTheirRanges) {
  DepthOptions o = SceneOptions();
  o.roi_fine_step = true;
  // Two overlapping boxes merge into one domain; one has no range: the union with the image's.
  const Roi a{100, 50, 250, 180}, b{200, 120, 300, 230};
  const DepthResult both = EstimateDepth(*bundle_, {a, b}, o, {{7.0, 9.0}, {8.0, 11.0}});
  ASSERT_EQ(both.roi_sweeps.size(), 2u);
  EXPECT_EQ(both.roi_sweeps[0].domain, both.roi_sweeps[1].domain);
  EXPECT_EQ(both.roi_sweeps[0].range.min_depth, 7.0);
  EXPECT_EQ(both.roi_sweeps[0].range.max_depth, 11.0);
  const DepthResult one = EstimateDepth(*bundle_, {a, b}, o, {{7.0, 9.0}, {}});
  EXPECT_EQ(one.roi_sweeps[1].range.min_depth, 6.0);
  EXPECT_EQ(one.roi_sweeps[1].range.max_depth, 14.0);
}

// By default a range of its own is swept at the image's step: the image sweep's planes that hold
// the range (at least 2 x band_planes of them), so the RoI's depths agree with the image range's.
TEST_F(DepthEngineTest, OwnRangesAreSweptAtTheImageStep) {
  DepthOptions o = SceneOptions();
  o.plane_sets[0].num_planes = 128;  // over 6 - 14 m
  const Roi a{100, 50, 250, 180}, b{200, 120, 300, 230};
  const DepthResult own = EstimateDepth(*bundle_, {a, b}, o, {{7.0, 9.0}, {8.0, 11.0}});
  const DepthResult image = EstimateDepth(*bundle_, {a, b}, o);
  const RoiSweep& s = own.roi_sweeps[0];
  EXPECT_TRUE(s.own_range);
  EXPECT_LE(s.range.min_depth, 7.0);
  EXPECT_GE(s.range.max_depth, 11.0);
  EXPECT_NEAR(s.inverse_depth_step, PlaneStep(o), 1e-12);
  EXPECT_LT(s.num_planes, 128);
  EXPECT_GE(s.num_planes, 32);
  // The image planes over 7 - 11 m, rounded up to a multiple of 32 (whole SIMD vectors in the
  // fine and the coarse pass).
  EXPECT_EQ(s.num_planes % 32, 0);
  EXPECT_LT(s.num_planes, 127 * (1 / 7.0 - 1 / 11.0) / (1 / 6.0 - 1 / 14.0) + 2 + 32);
  // The same planes as the image sweep's inside the range: the depths agree within one step.
  long long n = 0, close = 0;
  for (int y = 0; y < own.depth.height(); ++y)
    for (int x = 0; x < own.depth.width(); ++x) {
      if (own.depth(x, y) <= 0 || image.depth(x, y) <= 0) continue;
      ++n;
      close += std::abs(1 / own.depth(x, y) - 1 / image.depth(x, y)) <= PlaneStep(o);
    }
  ASSERT_GT(n, 1000);
  EXPECT_GT(static_cast<double>(close) / n, 0.97);
}

TEST(DepthRangeTest, PerRoiRangesFromThePointsInsideEachBox) {
  const Camera cam = Camera::FromIntrinsics(100, 100, 50, 50, 100, 100);
  std::vector<Eigen::Vector3d> points;
  // 20 points at z = 10 in the left half, 20 at z = 20 in the right half, 3 at z = 40 at the top.
  for (int i = 0; i < 20; ++i) {
    points.emplace_back((-40.0 + i) / 100 * 10, 0.0, 10.0);  // u = 10..29
    points.emplace_back((10.0 + i) / 100 * 20, 0.0, 20.0);   // u = 60..79
  }
  for (int i = 0; i < 3; ++i) points.emplace_back(0.0, -0.45 * 40, 40.0);  // v = 5
  const std::vector<Roi> rois = {{0, 20, 50, 80}, {50, 20, 100, 80}, {0, 0, 100, 10}};
  const std::vector<DepthRange> r = RoiDepthRangesFromPoints(cam, rois, points, 16, 0, 100, 0.1);
  ASSERT_EQ(r.size(), 3u);
  EXPECT_NEAR(r[0].min_depth, 9.0, 1e-9);
  EXPECT_NEAR(r[0].max_depth, 11.0, 1e-9);
  EXPECT_NEAR(r[1].min_depth, 18.0, 1e-9);
  EXPECT_NEAR(r[1].max_depth, 22.0, 1e-9);
  EXPECT_TRUE(r[2].empty());  // 3 points < 16: the image range
  EXPECT_THROW(RoiDepthRangesFromPoints(cam, rois, points, 4), InputError);
}

TEST_F(DepthEngineTest, UpsampledMatchingSimdEqualsScalarAndStaysAccurate) {
  DepthOptions o = SceneOptions();
  const DepthResult nearest = EstimateDepth(*bundle_, {}, o);
  o.matching_upsampling = 2;
  const DepthResult simd = SimdRunEqualToScalar(o);
  const ImageF32 gt = testing::GroundTruth(*spec_, simd.camera);
  const PixelRect inner{10, 10, 150, 110};
  const double e_nearest = MedianInverseError(nearest.depth, gt, inner);
  const double e_up = MedianInverseError(simd.depth, gt, inner);
  std::printf("scene: median inverse-depth error, nearest %.3g, 2x upsampled matching %.3g\n",
              e_nearest, e_up);
  // On this rendered scene 2x upsampling is less accurate than nearest sampling (a far bias of
  // about 0.1 px of disparity; on the synthetic flight and Tsukuba it is more accurate, see
  // docs/depth.md); it must stay well within one plane step.
  EXPECT_LT(e_up, 0.5 * PlaneStep(o));
  EXPECT_GT(ShareWithin(simd.depth, gt, PlaneStep(o), 1.0, 10), 0.90);
  // Selective with its Census footprints in the upsampled views: same as full inside the box.
  ExpectSelectiveAgreesWithFullInBox(o, simd);
}

TEST_F(DepthEngineTest, SetDepthRangeMatchesAFreshEngine) {
  DepthOptions o = SceneOptions();
  auto engine = DepthEngine::Create(o);
  engine->Run(*bundle_, {});
  const double lo = 0.9 * o.min_depth, hi = 1.1 * o.max_depth;
  engine->SetDepthRange(lo, hi);
  const DepthResult reused = engine->Run(*bundle_, {});
  o.min_depth = lo;
  o.max_depth = hi;
  const DepthResult fresh = EstimateDepth(*bundle_, {}, o);
  EXPECT_TRUE(SameImage(reused.depth, fresh.depth));
  EXPECT_TRUE(SameImage(reused.plane_index, fresh.plane_index));
  EXPECT_THROW(engine->SetDepthRange(5.0, 1.0), InputError);
  EXPECT_DOUBLE_EQ(engine->options().min_depth, lo);  // unchanged after the rejected call
}

TEST(DepthOptionsTest, ValidateAndJsonRoundTrip) {
  DepthOptions o;
  EXPECT_EQ(o.Validate().field, "min_depth");  // the range is unset
  o.min_depth = 2;
  EXPECT_EQ(o.Validate().field, "max_depth");
  EXPECT_NE(o.Validate().detail.find("above min_depth = 2"), std::string::npos);
  o.max_depth = 30;
  EXPECT_TRUE(o.Validate().empty());
  o.plane_sets.push_back(PlaneSet{{0, 0.7, -0.7}, 32});
  o.p1 = 7;
  o.refine = false;
  const DepthOptions back = DepthOptionsFromJsonString(ToJsonString(o));
  EXPECT_EQ(ToJsonString(back), ToJsonString(o));
  EXPECT_EQ(back.TotalPlanes(), 160);
  DepthOptions bad = o;
  bad.scale = 0;
  EXPECT_EQ(bad.Validate().field, "scale");
  EXPECT_EQ(bad.Validate().detail, "= 0 must be in (0, 1]");
  EXPECT_EQ(bad.Validate().message(), "scale = 0 must be in (0, 1]");
  bad = o;
  bad.p2 = 1;
  EXPECT_EQ(bad.Validate().field, "p2");
  EXPECT_EQ(bad.Validate().detail, "= 1 must be in [7, 1000] (P2 >= P1)");
  bad = o;
  bad.plane_sets[0].num_planes = 600;
  EXPECT_EQ(bad.Validate().field, "plane_sets[0].num_planes");
  bad = o;
  bad.ambiguous_band_planes = 20;
  EXPECT_EQ(bad.Validate().field, "ambiguous_band_planes");
  // Outside [band_planes, max_band_planes] it is clamped, so presets and flags combine freely.
  DepthOptions accurate_narrow = o;
  ApplyQuality(DepthQuality::kAccurate, &accurate_narrow);
  accurate_narrow.max_band_planes = 64;
  EXPECT_TRUE(accurate_narrow.Validate().empty());
  bad = o;
  bad.plane_sets[1].normal = {0, 1, 0};
  EXPECT_EQ(bad.Validate().field, "plane_sets[1].normal");
  EXPECT_THROW(DepthOptionsFromJsonString("{\"scael\": 0.5}"), InputError);
  try {
    DepthEngine::Create(bad);
    ADD_FAILURE() << "invalid options accepted";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "plane_sets[1].normal");
  }
}

// A preset sets its fields and nothing else; in JSON it applies before the other keys.
TEST(DepthOptionsTest, QualityPresets) {
  DepthOptions o;
  o.scale = 1.0;
  o.p1 = 7;
  ApplyQuality(DepthQuality::kAccurate, &o);
  EXPECT_EQ(o.matching_upsampling, 2);
  EXPECT_TRUE(o.bilinear_sampling);
  EXPECT_EQ(o.TotalPlanes(), 128);
  EXPECT_EQ(o.max_band_planes, 128);
  EXPECT_EQ(o.ambiguous_band_planes, 128);
  EXPECT_EQ(o.scale, 1.0);
  EXPECT_EQ(o.p1, 7);
  ApplyQuality(DepthQuality::kFast, &o);
  EXPECT_EQ(o.TotalPlanes(), 64);
  EXPECT_EQ(o.matching_upsampling, 1);
  EXPECT_FALSE(o.bilinear_sampling);
  EXPECT_EQ(o.max_band_planes, 64);
  EXPECT_EQ(o.ambiguous_band_planes, 48);
  DepthOptions balanced;
  ApplyQuality(DepthQuality::kBalanced, &balanced);
  EXPECT_EQ(ToJsonString(balanced), ToJsonString(DepthOptions{}));  // the defaults
  for (DepthQuality q : {DepthQuality::kFast, DepthQuality::kBalanced, DepthQuality::kAccurate}) {
    EXPECT_EQ(DepthQualityFromString(ToString(q)), q);
  }
  EXPECT_FALSE(DepthQualityFromString("best").has_value());
  const DepthOptions j =
      DepthOptionsFromJsonString(R"({"quality": "accurate", "matching_upsampling": 1})");
  EXPECT_EQ(j.matching_upsampling, 1);  // the explicit key wins over the preset
  EXPECT_TRUE(j.bilinear_sampling);
  EXPECT_THROW(DepthOptionsFromJsonString(R"({"quality": "best"})"), InputError);
}

std::string InputErrorMessage(const std::function<void()>& fn) {
  try {
    fn();
  } catch (const InputError& e) {
    return e.what();
  }
  return "no InputError";
}

TEST(DepthOptionsTest, JsonIntegersAreRangeCheckedBeforeConversion) {
  // A float that does not fit int was an undefined cast inside nlohmann's get<int>().
  EXPECT_EQ(InputErrorMessage([] { DepthOptionsFromJsonString(R"({"num_threads": 1e300})"); }),
            "depth option 'num_threads': 1e+300 is not an integer in -2147483648..2147483647");
  EXPECT_EQ(InputErrorMessage([] { DepthOptionsFromJsonString(R"({"roi_margin": 2.5})"); }),
            "depth option 'roi_margin': 2.5 is not an integer in -2147483648..2147483647");
  EXPECT_EQ(InputErrorMessage([] {
              DepthOptionsFromJsonString(R"({"plane_sets": [{"num_planes": 4294967296}]})");
            }),
            "plane set option 'num_planes': 4294967296 is above 2147483647");
  EXPECT_EQ(DepthOptionsFromJsonString(R"({"roi_margin": 12.0})").roi_margin, 12);
}

TEST(DepthRangeTest, FromPointsPercentilesAndMargin) {
  const Camera cam = Camera::FromIntrinsics(100, 100, 50, 50, 100, 100);
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i <= 100; ++i) pts.emplace_back(0.01 * (i % 7), 0.0, 10.0 + i * 0.1);
  pts.emplace_back(0, 0, -5);    // behind
  pts.emplace_back(100, 0, 10);  // outside the image
  const DepthRange r = DepthRangeFromPoints(cam, pts, 0.0, 100.0, 0.1);
  EXPECT_NEAR(r.min_depth, 9.0, 1e-9);
  EXPECT_NEAR(r.max_depth, 22.0, 1e-9);
  const DepthRange r2 = DepthRangeFromPoints(cam, pts, 10.0, 90.0, 0.0);
  EXPECT_NEAR(r2.min_depth, 11.0, 1e-9);
  EXPECT_NEAR(r2.max_depth, 19.0, 1e-9);
  EXPECT_THROW(DepthRangeFromPoints(cam, {}, 2, 98, 0.1), InputError);
}

TEST(SweepPlanesTest, UniformInverseDepthAndTiltedSets) {
  DepthOptions o;
  o.min_depth = 5;
  o.max_depth = 20;
  o.plane_sets = {PlaneSet{{0, 0, -1}, 4}, PlaneSet{{0, 0.6, -0.8}, 3}};
  const Camera cam = Camera::FromIntrinsics(100, 100, 50, 50, 100, 100);
  const auto planes = MakeSweepPlanes(o);
  ASSERT_EQ(planes.size(), 7u);
  EXPECT_NEAR(planes[0].distance, 5, 1e-12);
  EXPECT_NEAR(planes[3].distance, 20, 1e-12);
  EXPECT_NEAR(1 / planes[1].distance - 1 / planes[0].distance,
              1 / planes[2].distance - 1 / planes[1].distance, 1e-12);
  // The tilted set passes through the principal-ray points at depths 5 and 20.
  EXPECT_NEAR(RayPlaneDepth(cam, Vector2d(50, 50), planes[4].normal, planes[4].distance), 5, 1e-9);
  EXPECT_NEAR(RayPlaneDepth(cam, Vector2d(50, 50), planes[6].normal, planes[6].distance), 20, 1e-9);
  EXPECT_EQ(planes[5].set, 1);
}

TEST(EstimateDepthTest, RejectsBadBundles) {
  SceneSpec s;
  s.width = 40;
  s.height = 30;
  testing::OwnedBundle scene = RenderBundle(s);
  Bundle b = scene.bundle;
  DepthOptions o = SceneOptions();
  b.matching[2].image = {};
  EXPECT_THROW(EstimateDepth(b, {}, o), InputError);
  EXPECT_THROW(EstimateDepth(scene.bundle, {Roi{10, 10, 50, 20}}, o), InputError);  // outside
}

}  // namespace
}  // namespace skysweep::depth
