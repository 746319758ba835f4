// Options of the selective multi-view plane-sweep depth engine (Ruf, Thiel & Weinmann, ISPRS 2018,
// Sec. 3.2): plane sets, matching cost, SGM penalties, refinement and post-processing.
//
// Cost scale (defines what P1 / P2 mean): the matching cost of a pixel and plane is the Hamming
// distance of 9x7 Census descriptors (62 bits, 0..62) averaged over the two views of the better
// subset ({ref-1, ref-2} or {ref+1, ref+2}). P1 and P2 are in these units ("bits per view"), so the
// paper-like defaults P1 = 5, P2 = 50 mean "5 resp. 50 differing Census bits". Internally the
// engine works in half-bits (cost = sum of the two views' Hamming distances, 0..124; penalties
// 2 * P1, 2 * P2) so all SGM arithmetic is exact integer arithmetic.
#pragma once

#include <array>
#include <nlohmann/json_fwd.hpp>
#include <optional>
#include <string>
#include <vector>

#include "skysweep/core/error.h"

namespace skysweep::depth {

// A set of planes sharing one normal, their distances sampled uniformly in inverse distance.
// The distance range of a set follows from the depth range: the plane of the set through the
// point at depth z on the reference principal ray has distance d = -z * n^T K^-1 (cx, cy, 1).
struct PlaneSet {
  // Unit normal in the REFERENCE camera frame, pointing towards the camera (see camera.h);
  // normalised on use. Default: fronto-parallel to the reference camera. Must satisfy
  // n_z < -0.05 (the plane must face the camera along the principal ray).
  std::array<double, 3> normal = {0.0, 0.0, -1.0};
  // Number of planes of this set, [2, 512].
  int num_planes = 128;
};

struct DepthOptions {
  // Processing scale relative to the bundle's input images, (0, 1]. The paper halves the images
  // (0.5). All outputs (depth, confidence, plane index, camera) are at this scale.
  double scale = 0.5;
  // Depth range in metres (z-depth along the reference optical axis), 0 < min_depth < max_depth.
  // Required: give it, or derive it with DepthRangeFromPoints (depth_engine.h).
  double min_depth = 0.0;
  double max_depth = 0.0;
  // Plane sets; all planes compete in one cost volume. Total planes in [2, 1024]. The optimized
  // SGM kernels need the total to be a multiple of 16 (as OpenCV's numDisparities); other totals
  // run on the scalar reference kernels (same results, slower).
  std::vector<PlaneSet> plane_sets = {PlaneSet{}};
  // Standard deviation (pixels at processing scale) of a Gaussian applied to the gray images
  // before the Census transform, [0, 5]; 0 = off. Deviation from the paper (which does not say it
  // pre-filters): Census bits of near-uniform regions flip with sensor noise; sigma 0.8 roughly
  // halves the Tsukuba bad-pixel rate (docs/depth.md). LSD always sees the unfiltered image.
  double census_prefilter_sigma = 0.8;
  // SGM penalties in "bits per view" (see the cost scale above), 0 <= P1 <= P2 <= 1000.
  // P1 applies to a plane-index change of 1 along a path, P2 to larger changes.
  double p1 = 5.0;
  double p2 = 50.0;
  // Replace P2 by P1 at pixels on line segments of the reference image found by the LSD
  // (cv::LineSegmentDetector), so depth may jump along building edges (the paper's scheme).
  bool lsd_adaptive_p2 = true;
  // LSD segments shorter than this (pixels at processing scale) are ignored, [0, 1e4].
  double lsd_min_length = 8.0;
  // Width in pixels of the rasterised segments, [1, 9].
  int lsd_line_width = 1;
  // Selective mode: each RoI box is grown by this many pixels (processing scale, clipped to the
  // image) to form its SGM domain, so paths enter the box with context; only the box's own
  // pixels are written. Overlapping domains are merged when their bounding rectangle is at most
  // 1.3x the area they cover (depth_engine.cc). [0, 256]; 0 = the box alone is the domain (the
  // paper's scheme). 16 px: selective agrees with full on >= 95 % of RoI pixels (synth test).
  int roi_margin = 16;
  // Per-RoI plane sweeps: each SGM domain sweeps the depth range of its own RoIs (given to
  // DepthEngine::Run, e.g. from the sparse points inside each box: RoiDepthRangesFromPoints) with
  // the plane sets above and its own homographies, so with the same plane count a small building
  // gets a much finer depth step. Domains of merged RoIs take the union of their ranges; a RoI
  // without a range of its own uses min_depth..max_depth. Only matters when RoIs and their ranges
  // are given. Off = every domain sweeps min_depth..max_depth (the paper's single plane set).
  bool per_roi_planes = true;
  // How a domain sweeps a range of its own (per_roi_planes): false = at the image sweep's step,
  // the image's planes inside the range (at least 2 x band_planes): a building's sweep costs its
  // share of the depth range, and coarse-to-fine bands stay as wide as the image's; true = all
  // planes of the plane sets over the own range, a finer step (its bands widen to span the same
  // depths, so it costs more than the image's planes).
  bool roi_fine_step = false;
  // Sampling of the matching images through the homographies: false = nearest neighbour (the
  // descriptor of the pixel containing the mapped point, the paper's scheme); true = the bilinear
  // interpolation of the Hamming costs of the four pixels around it (stages.h), so the cost
  // varies smoothly with sub-pixel shifts and planes finer than a pixel step can be told apart
  // (about 4x the cost stage's work).
  bool bilinear_sampling = false;
  // Sub-pixel matching: the matching images are upsampled by this factor (bilinear, 1 or 2)
  // before their Census, whose window is dilated by the same factor (the same 9x7 pixels), and the
  // homographies map into the upsampled grid, so samples snap to 1 / factor pixel instead of one
  // pixel. 2 costs 4x the matching images' Census work and memory; the cost stage is unchanged.
  int matching_upsampling = 1;
  // Coarse-to-fine sweep: first the exact sweep at half resolution with half the planes of each
  // set, then at full resolution only a band of consecutive planes per pixel around its coarse
  // depth, matched and aggregated by a band-limited SGM (src/depth/coarse_to_fine.h). A band spans
  // the coarse depths of the pixel's neighbourhood, band_planes wide at least (smooth surfaces)
  // and max_band_planes at most (depth edges), ambiguous_band_planes at least where the coarse cost
  // is ambiguous. With RoIs the coarse pass runs around the SGM domains only (coarse_min_size).
  // Off = the exact sweep, every plane at full resolution (the paper's scheme, the reference and
  // the oracle of the tests). Runs the exact sweep when the total plane count is not above
  // band_planes, and on images whose coarse image is below coarse_min_size. Accuracy and time of
  // both: docs/depth.md.
  bool coarse_to_fine = true;
  // Narrowest and widest band, multiples of 16, 16 <= band_planes <= max_band_planes <= 512.
  int band_planes = 16;
  int max_band_planes = 64;
  // Band of the pixels whose coarse winner is ambiguous (coarse confidence below 0.1), a multiple
  // of 16 in [16, 512]; used clamped into [band_planes, max_band_planes].
  int ambiguous_band_planes = 48;
  // Context of the coarse pass, in coarse-image pixels. Images whose coarse image is smaller than
  // this on a side run the exact sweep (on a 160x120 image, coarse 80x60, the coarse-to-fine sweep
  // keeps 0.85 of the pixels within one plane step against the exact sweep's 0.99). With RoIs the
  // coarse pass of an SGM domain covers at least half of it on each side (the domain's coarse rect
  // grown around its centre; overlapping ones merged, coarse_to_fine.h: PlanCoarseDomains), so
  // SGM's paths reach a small box's pixels with context. [0, 4096]; 0 = every image, no context
  // beyond the domains.
  int coarse_min_size = 96;
  // Sub-plane refinement by a parabola through the aggregated costs of the winner and its two
  // neighbours in index space (inverse distance is interpolated). Off = the paper's WTA.
  bool refine = true;
  // 3x3 median of the depth map over the valid pixels of each window (the paper's median).
  bool median = true;
  // Pixels whose confidence (relative cost margin, see DepthResult) is below this are set to
  // invalid (depth 0), [0, 1]. 0 keeps every pixel.
  double min_confidence = 0.0;
  // Worker threads, 0 = the default (hardware concurrency), [0, 256]. Results do not depend on it.
  int num_threads = 0;
  // Use the SIMD kernels (AVX2 / AVX-512 with runtime dispatch). Off = scalar reference kernels
  // (bit-identical results, for testing and for CPUs without AVX2).
  bool use_simd = true;

  int TotalPlanes() const;
  // Empty when valid, else the first field at fault and its accepted range.
  FieldError Validate() const;
};

// Named trade-offs between accuracy and time (`--quality`, the options JSON's "quality", Python
// DepthOptions(quality=...)); each sets only the fields it names, the rest stay as they are.
// Their accuracy and time, measured, are in docs/depth.md.
//   fast      64 fronto-parallel planes (half the cost volume), nearest sampling
//   balanced  128 planes, nearest sampling (the defaults)
//   accurate  128 planes, matching_upsampling 2 and bilinear_sampling (sub-pixel matching),
//             max_band_planes and ambiguous_band_planes 128 (fast and balanced: 64, 48)
enum class DepthQuality { kFast, kBalanced, kAccurate };
const char* ToString(DepthQuality quality);
std::optional<DepthQuality> DepthQualityFromString(const std::string& name);
void ApplyQuality(DepthQuality quality, DepthOptions* options);

void to_json(nlohmann::json& j, const PlaneSet& s);
void from_json(const nlohmann::json& j, PlaneSet& s);
void to_json(nlohmann::json& j, const DepthOptions& o);
// Missing keys keep their defaults; unknown keys are an InputError naming them. "quality" (a
// DepthQuality name) is applied first, the other keys after it.
void from_json(const nlohmann::json& j, DepthOptions& o);
std::string ToJsonString(const DepthOptions& o);
DepthOptions DepthOptionsFromJsonString(const std::string& text);

}  // namespace skysweep::depth
