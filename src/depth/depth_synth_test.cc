// Synthetic-flight accuracy of the depth engine (skysweep::synth in memory, exact ground truth):
// (1) share of ground-truth pixels within one plane step inside building boxes, defaults;
// (2) a 3-px band around depth discontinuities, LSD-adaptive P2 vs constant P2;
// (3) selective (building boxes as RoIs) vs full: agreement within one plane step.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>

#include "skysweep/depth/depth_engine.h"
#include "skysweep/synth/synth.h"

namespace skysweep::depth {
namespace {

struct Flight {
  std::vector<synth::RenderedFrame> frames;  // the pixels the bundle's views point into
  Bundle bundle;
  ImageF32 gt;            // ground truth at processing scale (0 = unusable pixel)
  std::vector<Roi> rois;  // non-ignored building boxes of the reference, input pixels
  std::vector<PixelRect> boxes_proc;
  DepthOptions options;  // defaults + depth range from the ground truth
};

// Ground truth at scale 0.5: the 2x2 input block of each output pixel, kept when its four
// depths agree within 0.5 % (else the pixel straddles a discontinuity and is left out).
ImageF32 HalfScaleGroundTruth(const ImageF32& d) {
  ImageF32 gt(d.width() / 2, d.height() / 2);
  for (int y = 0; y < gt.height(); ++y) {
    for (int x = 0; x < gt.width(); ++x) {
      float v[4] = {d(2 * x, 2 * y), d(2 * x + 1, 2 * y), d(2 * x, 2 * y + 1),
                    d(2 * x + 1, 2 * y + 1)};
      const float lo = std::min(std::min(v[0], v[1]), std::min(v[2], v[3]));
      const float hi = std::max(std::max(v[0], v[1]), std::max(v[2], v[3]));
      gt(x, y) = (lo > 0 && hi <= lo * 1.005f) ? 0.25f * (v[0] + v[1] + v[2] + v[3]) : 0.0f;
    }
  }
  return gt;
}

const Flight& GetFlight() {
  static std::unique_ptr<Flight> f = [] {
    auto fl = std::make_unique<Flight>();
    synth::FlightOptions o;
    o.frames = 5;
    o.width = 1280;
    o.height = 720;
    fl->frames = synth::RenderFlight(o, 7);
    const std::vector<synth::RenderedFrame>& frames = fl->frames;
    fl->bundle = synth::FrameBundle(frames, 2);
    fl->gt = HalfScaleGroundTruth(frames[2].depth);
    std::vector<Eigen::Vector3d> points;
    const ImageF32& d = frames[2].depth;
    for (int y = 0; y < d.height(); y += 4)
      for (int x = 0; x < d.width(); x += 4)
        if (d(x, y) > 0)
          points.push_back(frames[2].camera.BackProject(Vector2d(x + 0.5, y + 0.5), d(x, y)));
    const DepthRange range = DepthRangeFromPoints(frames[2].camera, points, 1.0, 99.0, 0.1);
    fl->options.min_depth = range.min_depth;
    fl->options.max_depth = range.max_depth;
    for (const synth::BuildingBox& b : frames[2].boxes) {
      if (b.ignore) continue;
      fl->rois.push_back(
          Roi{double(b.x0), double(b.y0), double(b.x1), double(b.y1), 1.0f, "building"});
      fl->boxes_proc.push_back(
          fl->rois.back().Scaled(0.5).CoveredPixels(fl->gt.width(), fl->gt.height()));
    }
    return fl;
  }();
  return *f;
}

double Step(const DepthOptions& o) {
  return (1.0 / o.min_depth - 1.0 / o.max_depth) / (o.TotalPlanes() - 1);
}

bool Within(float est, float gt, double step) {
  return est > 0 && std::abs(1.0 / est - 1.0 / gt) <= step;
}

bool InBoxes(const std::vector<PixelRect>& boxes, int x, int y) {
  for (const PixelRect& r : boxes)
    if (x >= r.x0 && x < r.x1 && y >= r.y0 && y < r.y1) return true;
  return false;
}

TEST(DepthSynthTest, BuildingPixelsWithinOnePlaneStep) {
  const Flight& f = GetFlight();
  ASSERT_FALSE(f.rois.empty());
  const DepthResult r = EstimateDepth(f.bundle, {}, f.options);
  ASSERT_EQ(r.depth.width(), f.gt.width());
  long long n = 0, good = 0;
  for (int y = 0; y < f.gt.height(); ++y)
    for (int x = 0; x < f.gt.width(); ++x) {
      if (f.gt(x, y) <= 0 || !InBoxes(f.boxes_proc, x, y)) continue;
      ++n;
      good += Within(r.depth(x, y), f.gt(x, y), Step(f.options));
    }
  const double share = double(good) / n;
  std::printf(
      "synth flight: %lld GT pixels in %zu building boxes, within one plane step: %.4f "
      "(depth range %.1f - %.1f m, 128 planes)\n",
      n, f.rois.size(), share, f.options.min_depth, f.options.max_depth);
  EXPECT_GT(share, 0.60);
}

TEST(DepthSynthTest, LsdAdaptiveP2HelpsAtDiscontinuities) {
  const Flight& f = GetFlight();
  // Band: pixels within 3 px of a depth discontinuity (> 3 % jump between 4-neighbours) with GT.
  const int w = f.gt.width(), h = f.gt.height();
  std::vector<std::uint8_t> edge(w * h, 0), band(w * h, 0);
  for (int y = 0; y + 1 < h; ++y)
    for (int x = 0; x + 1 < w; ++x) {
      const float a = f.gt(x, y), b = f.gt(x + 1, y), c = f.gt(x, y + 1);
      if (a <= 0) continue;
      if ((b > 0 && std::abs(a - b) > 0.03f * std::min(a, b)) ||
          (c > 0 && std::abs(a - c) > 0.03f * std::min(a, c)))
        edge[y * w + x] = 1;
    }
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      if (!edge[y * w + x]) continue;
      for (int dy = -3; dy <= 3; ++dy)
        for (int dx = -3; dx <= 3; ++dx) {
          const int xx = x + dx, yy = y + dy;
          if (xx >= 0 && yy >= 0 && xx < w && yy < h) band[yy * w + xx] = 1;
        }
    }
  auto score = [&](bool lsd) {
    DepthOptions o = f.options;
    o.lsd_adaptive_p2 = lsd;
    const DepthResult r = EstimateDepth(f.bundle, {}, o);
    long long n = 0, good = 0;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        if (!band[y * w + x] || f.gt(x, y) <= 0) continue;
        ++n;
        good += Within(r.depth(x, y), f.gt(x, y), Step(o));
      }
    return double(good) / n;
  };
  const double with_lsd = score(true), constant = score(false);
  std::printf(
      "synth flight: 3-px discontinuity band within one plane step: LSD-adaptive P2 %.4f, "
      "constant P2 %.4f\n",
      with_lsd, constant);
  EXPECT_GT(with_lsd, constant);
}

TEST(DepthSynthTest, SelectiveAgreesWithFull) {
  // Issue target: >= 95 % within one plane step. 128 planes over 67-181 m are 0.15-0.3 px of
  // disparity apart, finer than the nearest-neighbour sampling, so cost plateaus span several
  // planes and truncated SGM paths can pick another plane of the same plateau; the 16-px domain
  // margin and the merging of overlapping domains give the paths enough context (measured
  // 0.956; 0.85 with bare boxes, 0.90 with an 8-px margin and no merging).
  const Flight& f = GetFlight();
  const DepthResult full = EstimateDepth(f.bundle, {}, f.options);
  const DepthResult sel = EstimateDepth(f.bundle, f.rois, f.options);
  long long n = 0, agree1 = 0, agree2 = 0;
  for (int y = 0; y < f.gt.height(); ++y)
    for (int x = 0; x < f.gt.width(); ++x) {
      if (!InBoxes(f.boxes_proc, x, y)) {
        ASSERT_EQ(sel.depth(x, y), 0.0f);
        continue;
      }
      ++n;
      const float d = std::abs(sel.plane_index(x, y) - full.plane_index(x, y));
      agree1 += sel.plane_index(x, y) >= 0 && d <= 1.0f;
      agree2 += sel.plane_index(x, y) >= 0 && d <= 2.0f;
    }
  const double share1 = double(agree1) / n, share2 = double(agree2) / n;
  std::printf(
      "synth flight: selective vs full on %lld RoI pixels: within one plane step %.4f, "
      "within two %.4f (RoI share %.3f; time %.0f vs %.0f ms)\n",
      n, share1, share2, sel.roi_area_share, sel.timings.TotalMs(), full.timings.TotalMs());
  EXPECT_GE(share1, 0.95);
  EXPECT_GE(share2, 0.95);
}

}  // namespace
}  // namespace skysweep::depth
