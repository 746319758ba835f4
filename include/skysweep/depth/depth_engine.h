// Selective multi-view plane-sweep depth estimation (Ruf, Thiel & Weinmann, ISPRS 2018, Sec. 3.2):
// 9x7 Census, plane-induced homographies, occlusion-aware subset costs (Kang et al. 2001), 8-path
// SGM with LSD-adaptive P2, WTA + parabola refinement, ray-plane depth, 3x3 median.
// Deviation: warping is fused with matching and evaluated only at RoI pixels (the paper warps the
// whole image per plane on the GPU); the Census of each image is computed only over the pixels
// the domains' sweeps can sample (their footprints). Per-RoI plane sweeps (the paper's future
// work): with DepthOptions::per_roi_planes each domain sweeps its own depth range.
//
// Coordinates: RoIs are given in the bundle's INPUT reference-image pixels (roi.h); every output
// is at PROCESSING scale (options.scale), with DepthResult::camera the matching camera.
// Selective mode: each RoI box (scaled, CoveredPixels, grown by roi_margin) is its own SGM domain;
// overlapping domains are merged into their bounding box when it adds little area. Overlapping
// boxes: each pixel takes the result of the box with the higher confidence there (ties: earlier
// box). Outside every box: depth 0, confidence 0, plane_index -1.
#pragma once

#include <Eigen/Core>
#include <memory>
#include <vector>

#include "skysweep/core/bundle.h"
#include "skysweep/core/camera.h"
#include "skysweep/core/image.h"
#include "skysweep/core/roi.h"
#include "skysweep/core/timer.h"
#include "skysweep/depth/depth_options.h"

namespace skysweep::depth {

struct DepthRange {
  double min_depth = 0;  // metres; 0 (with max_depth 0) = no range of its own
  double max_depth = 0;
  bool empty() const { return !(min_depth > 0); }
};

// The sweep one RoI was matched with (DepthResult::roi_sweeps, one per input RoI, in order).
struct RoiSweep {
  int domain = -1;         // SGM domain of the RoI (merged RoIs share one); -1: covers no pixel
  DepthRange range;        // depth range of the domain's planes (metres, principal ray)
  bool own_range = false;  // the range comes from RoI ranges (else the image range)
  int num_planes = 0;      // planes of the domain's sweep (all plane sets)
  // Inverse-depth step of plane set 0 along the principal ray, 1/m:
  // (1 / min_depth - 1 / max_depth) / (planes of set 0 - 1); and the depth step it makes at
  // min_depth and at max_depth (metres).
  double inverse_depth_step = 0;
  double depth_step_near = 0;
  double depth_step_far = 0;
};

// {"domain", "range": [min, max], "own_range", "num_planes", "inverse_depth_step",
// "depth_step_near", "depth_step_far"}.
void to_json(nlohmann::json& j, const RoiSweep& s);
void from_json(const nlohmann::json& j, RoiSweep& s);

struct DepthResult {
  ImageF32 depth;        // z-depth in metres, 0 = invalid (outside RoIs, low confidence, miss)
  ImageF32 confidence;   // (S2 - S1) / S2 in [0, 1]: S1 best aggregated cost, S2 best cost at
                         // least two planes away from the winner; 0 outside RoIs
  ImageF32 plane_index;  // winning plane (fractional after refinement) of the pixel's domain's
                         // sweep (see roi_sweeps), -1 outside RoIs
  StageTimings timings;  // preprocess, census_lsd (Census of the 5 images and LSD of the
                         // domains run as concurrent tasks), cost, sgm, wta, depth, median (ms)
  double roi_area_share = 1.0;       // pixels inside >= 1 box / all pixels (1 for the full image)
  Camera camera;                     // reference camera at processing scale (matches depth's size)
  std::vector<RoiSweep> roi_sweeps;  // one per input RoI (empty for the full image)
  // The whole image was matched: no RoIs, or their SGM domains (boxes grown by roi_margin,
  // merged, with bands widened for their own ranges) would have matched more cost-volume cells
  // than the whole image. The depth is still kept inside the boxes only; their sweeps are the
  // image's (roi_sweeps: domain 0, own_range false).
  bool matched_whole_image = true;
};

// z-depth range of the points in front of `camera` that project into its image: the
// [low, high] percentiles (0..100) widened by `margin` (relative: min * (1 - margin),
// max * (1 + margin)). Throws InputError when fewer than 8 points qualify (the message names
// min_depth and max_depth, the fields to set instead).
DepthRange DepthRangeFromPoints(const Camera& camera, const std::vector<Eigen::Vector3d>& points,
                                double low_percentile = 2.0, double high_percentile = 98.0,
                                double margin = 0.1);

// Per-RoI depth ranges for DepthEngine::Run: for each box (pixels of `camera`'s image), the
// DepthRangeFromPoints range (same percentiles and margin) of the points in front of `camera`
// that project into the box; an empty range (= the image range) when fewer than `min_points`
// do. Throws InputError for invalid percentiles, margin or min_points < 8.
std::vector<DepthRange> RoiDepthRangesFromPoints(const Camera& camera, const std::vector<Roi>& rois,
                                                 const std::vector<Eigen::Vector3d>& points,
                                                 int min_points = 16, double low_percentile = 2.0,
                                                 double high_percentile = 98.0,
                                                 double margin = 0.1);

// The planes of the sweep in the reference frame at processing scale, in cost-volume order
// (set 0 first, each set from near to far).
struct SweepPlane {
  Eigen::Vector3d normal;
  double distance = 0;  // > 0
  int set = 0;          // index into DepthOptions::plane_sets
};
std::vector<SweepPlane> MakeSweepPlanes(const DepthOptions& options);
// The same plane sets over `range` instead of the options' range.
std::vector<SweepPlane> MakeSweepPlanes(const DepthOptions& options, const DepthRange& range);

// Reusable engine: owns the scratch buffers (cost volume, SGM sums, path buffers, Census images),
// which grow to the largest request and are then reused, so a sequence of key frames allocates
// once. Not thread-safe: one Run at a time per engine (it parallelises internally).
class DepthEngine {
 public:
  // Throws InputError with options.Validate()'s message when the options are invalid.
  static std::unique_ptr<DepthEngine> Create(const DepthOptions& options);
  virtual ~DepthEngine() = default;
  virtual const DepthOptions& options() const = 0;
  // Changes the depth range of later runs (each key-frame of a sequence has its own), keeping
  // the scratch buffers. Throws InputError unless 0 < min_depth < max_depth (finite).
  virtual void SetDepthRange(double min_depth, double max_depth) = 0;
  // `rois` empty = the full image. Throws InputError for an invalid bundle or boxes.
  DepthResult Run(const Bundle& bundle, const std::vector<Roi>& rois) {
    return Run(bundle, rois, {});
  }
  // Per-RoI plane sweeps: `roi_ranges` empty, or one range per RoI (RoiDepthRangesFromPoints);
  // with options().per_roi_planes each SGM domain sweeps the union of its RoIs' ranges (an empty
  // range stands for the image range, options().min_depth..max_depth) with the options' plane
  // sets, so a small building gets a fine depth step. Ignored without per_roi_planes. Throws
  // InputError for a count other than rois.size() or a range not 0 < min < max (finite).
  virtual DepthResult Run(const Bundle& bundle, const std::vector<Roi>& rois,
                          const std::vector<DepthRange>& roi_ranges) = 0;
  // Bytes currently held by the scratch buffers.
  virtual std::size_t ScratchBytes() const = 0;
};

// One-shot convenience: DepthEngine::Create(options)->Run(bundle, rois).
DepthResult EstimateDepth(const Bundle& bundle, const std::vector<Roi>& rois,
                          const DepthOptions& options,
                          const std::vector<DepthRange>& roi_ranges = {});

// Which kernels the optimized path uses on this CPU: "avx512", "avx2" or "scalar".
const char* ActiveSimdLevel();

}  // namespace skysweep::depth
