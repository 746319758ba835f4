// The selective plane-sweep depth engine (Ruf, Thiel & Weinmann, ISPRS 2018, Sec. 3.2): runs the
// stages of stages.h per SGM domain (the full image, or each RoI box) and fuses the domains.
// Deviations: warping is fused with matching and only evaluated inside the domains; overlapping
// boxes are resolved per pixel by the higher confidence.
#include "skysweep/depth/depth_engine.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

#include "coarse_to_fine.h"
#include "depth_conversion.h"
#include "domains.h"
#include "line_mask.h"
#include "preprocess.h"
#include "skysweep/core/error.h"
#include "skysweep/core/parallel.h"
#include "stages.h"
#include "warp_table.h"

namespace skysweep::depth {
namespace {

void CheckView(const BundleView& v, const char* what) {
  SKYSWEEP_REQUIRE(!v.image.empty()) << "bundle " << what << " image '" << v.name << "' is empty";
  SKYSWEEP_REQUIRE(v.image.channels == 1 || v.image.channels == 3 || v.image.channels == 4)
      << "bundle " << what << " image '" << v.name << "' has " << v.image.channels
      << " channels (expected 1 or 3)";
  SKYSWEEP_REQUIRE(v.camera.width() == v.image.width && v.camera.height() == v.image.height)
      << "bundle " << what << " image '" << v.name << "' is " << v.image.width << "x"
      << v.image.height << " but its camera is " << v.camera.width() << "x" << v.camera.height();
}

int ScaledSize(int size, double scale) {
  return std::max(1, static_cast<int>(std::lround(size * scale)));
}

// The sweep of one SGM domain: its depth range, planes and homographies.
struct DomainSweep {
  DepthRange range;
  bool own_range = false;
  std::vector<PlaneSet> sets;  // the options' plane sets, or fewer planes (PlaneSetsAtImageStep)
  std::vector<SweepPlane> planes;
  std::vector<std::uint8_t> refinable;
  WarpTable warps;
};

// A coarse pass of the coarse-to-fine sweep (CoarseDomain): its rect in the coarse images, the SGM
// domains it gives plane bands to, the union of their depth ranges, its planes (CoarsePlaneSets)
// and homographies between the coarse images, and its LSD mask: the index of the mask and the
// mask's full-resolution rect, which holds the pass (overlapping passes share one mask).
struct CoarseSweep {
  CoarseDomain domain;
  DepthRange range;
  std::vector<PlaneSet> fine_sets;  // the sets of a full-resolution sweep of `range`
  std::vector<PlaneSet> sets;       // CoarsePlaneSets(fine_sets)
  std::vector<SweepPlane> planes;
  std::vector<std::uint8_t> refinable;
  WarpTable warps;
  PixelRect line_rect;
  int line_mask = 0;
};

void CheckRoiRanges(const std::vector<DepthRange>& ranges, std::size_t num_rois) {
  if (ranges.empty()) return;
  SKYSWEEP_REQUIRE(ranges.size() == num_rois)
      << "roi_ranges has " << ranges.size() << " ranges for " << num_rois << " RoIs";
  for (std::size_t i = 0; i < ranges.size(); ++i) {
    const DepthRange& r = ranges[i];
    if (r.empty() && r.max_depth == 0) continue;
    SKYSWEEP_REQUIRE(r.min_depth > 0 && r.max_depth > r.min_depth && std::isfinite(r.max_depth))
        << "roi_ranges[" << i << "] = [" << r.min_depth << ", " << r.max_depth
        << "] must satisfy 0 < min_depth < max_depth (finite), or be [0, 0] for the image range";
  }
}

// The range a domain sweeps: the union of its RoIs' own ranges, widened to the image range when
// one of them has none; the image range without per-RoI ranges.
DepthRange DomainRange(const SgmDomain& domain, const std::vector<DepthRange>& roi_ranges,
                       const DepthRange& image, bool* own_range) {
  *own_range = false;
  if (roi_ranges.empty()) return image;
  DepthRange u;
  bool any_image = false;
  for (const int i : domain.rois) {
    const DepthRange& r = i >= 0 ? roi_ranges[i] : image;
    if (i < 0 || r.empty()) {
      any_image = true;
      continue;
    }
    u.min_depth = u.empty() ? r.min_depth : std::min(u.min_depth, r.min_depth);
    u.max_depth = std::max(u.max_depth, r.max_depth);
  }
  if (u.empty()) return image;
  *own_range = true;
  if (any_image) {
    u.min_depth = std::min(u.min_depth, image.min_depth);
    u.max_depth = std::max(u.max_depth, image.max_depth);
  }
  return u;
}

// 1 / min_depth - 1 / max_depth.
double InverseDepthExtent(const DepthRange& r) { return 1.0 / r.min_depth - 1.0 / r.max_depth; }

// The inverse-depth step of set 0 of `sets` over `r`.
double InverseDepthStep(const DepthRange& r, const std::vector<PlaneSet>& sets) {
  return InverseDepthExtent(r) / std::max(1, sets.front().num_planes - 1);
}

// MakeSweepPlanes of `sets` (instead of the options' sets) over `range`.
std::vector<SweepPlane> PlanesOf(const DepthOptions& options, const std::vector<PlaneSet>& sets,
                                 const DepthRange& range) {
  DepthOptions o = options;
  o.plane_sets = sets;
  return MakeSweepPlanes(o, range);
}

RoiSweep DescribeSweep(const DomainSweep& sweep, int domain) {
  RoiSweep s;
  s.domain = domain;
  s.range = sweep.range;
  s.own_range = sweep.own_range;
  s.num_planes = static_cast<int>(sweep.planes.size());
  const int n0 = sweep.sets.front().num_planes;
  s.inverse_depth_step = (1.0 / s.range.min_depth - 1.0 / s.range.max_depth) / (n0 - 1);
  s.depth_step_near = 1.0 / (1.0 / s.range.min_depth - s.inverse_depth_step) - s.range.min_depth;
  s.depth_step_far = s.range.max_depth - 1.0 / (1.0 / s.range.max_depth + s.inverse_depth_step);
  return s;
}

class DepthEngineImpl final : public DepthEngine {
 public:
  using DepthEngine::Run;
  explicit DepthEngineImpl(const DepthOptions& options) : options_(options) {}
  const DepthOptions& options() const override { return options_; }
  void SetDepthRange(double min_depth, double max_depth) override {
    DepthOptions o = options_;
    o.min_depth = min_depth;
    o.max_depth = max_depth;
    ThrowIfInvalid(o.Validate());
    options_ = o;
  }
  DepthResult Run(const Bundle& bundle, const std::vector<Roi>& rois,
                  const std::vector<DepthRange>& roi_ranges) override;
  std::size_t ScratchBytes() const override {
    std::size_t b = cost_.size() + 2 * sum_.size() + 2 * sgm_.buffer.size();
    for (const auto& m : line_masks_) b += m.capacity();
    for (const auto& c : census_) b += 8 * c.stride() * c.height();
    for (const auto& g : gray_) b += g.stride() * g.height();
    for (const auto& g : smooth_) b += g.stride() * g.height();
    for (const auto& g : upsampled_) b += g.stride() * g.height();
    for (const auto& c : coarse_census_) b += 8 * c.stride() * c.height();
    for (const auto& g : coarse_gray_) b += g.stride() * g.height();
    for (const auto& g : coarse_smooth_) b += g.stride() * g.height();
    return b + 8 * bands_.first.capacity();
  }

 private:
  // Coarse-to-fine sweep in effect (DepthOptions::coarse_to_fine, more planes than a band).
  bool CoarseToFine() const {
    return options_.coarse_to_fine && options_.TotalPlanes() > options_.band_planes;
  }
  // Gray images at processing scale into gray_ (and their half-size copies into coarse_gray_,
  // cameras into coarse_cams_, when coarse-to-fine); returns their cameras (0 = reference).
  std::array<Camera, 5> Preprocess(const Bundle& bundle);
  // SGM domains of the RoIs (PlanDomains) with their sweeps and coarse passes planned, or one
  // domain over the whole image holding every box when that matches fewer cost-volume cells
  // (PlannedCells): small images' margins and merges can make the boxes' domains nearly the
  // whole image, and per-RoI ranges widen their bands (DomainBandLimits), so they would cost
  // more than the full image. Sets *whole_image when it chose the latter.
  std::vector<SgmDomain> PlanMatching(const std::array<Camera, 5>& cams,
                                      const std::vector<Roi>& rois,
                                      const std::vector<DepthRange>& roi_ranges, int input_width,
                                      int input_height, bool* whole_image);
  // Cost-volume cells (pixels x planes; the cost, SGM and WTA stages all scale with them) the
  // planned sweeps of `domains` match: the coarse passes' cells and each domain's pixels times its
  // narrowest band, or times all its planes for the exact sweep.
  double PlannedCells(const std::vector<SgmDomain>& domains) const;
  // The band limits of domain `index` fed by coarse pass `coarse`, widened for its range.
  BandLimits DomainBandLimits(int index, int coarse) const;
  // The plane sets that sweep `range` and the range they sweep (*swept): at the image sweep's
  // step (PlaneSetsAtImageStep, at least 2 x band_planes planes), or the options' sets over
  // `range` itself with roi_fine_step.
  std::vector<PlaneSet> SweepSets(const DepthRange& range, DepthRange* swept) const;
  // Depth range, planes and homographies of each domain into sweeps_.
  void PlanSweeps(const std::array<Camera, 5>& cams, const std::vector<SgmDomain>& domains,
                  const std::vector<DepthRange>& roi_ranges);
  // Coarse-to-fine: the coarse passes of the domains (PlanCoarseDomains) into coarse_sweeps_,
  // each with the union of its domains' ranges; empty otherwise.
  void PlanCoarseSweeps(const std::vector<SgmDomain>& domains, int width, int height);
  // Per image, the rects whose Census the domains' sweeps read: the domain rects in the
  // reference, their sample footprints (SampleFootprint) in the matching views.
  std::array<std::vector<PixelRect>, 5> CensusFootprints(const std::vector<SgmDomain>& domains);
  // The same for the coarse passes' images (empty rects when not coarse-to-fine).
  std::array<std::vector<PixelRect>, 5> CoarseCensusFootprints() const;
  // The LSD masks into line_masks_, in order on a thread of their own (LSD is single-threaded) so
  // they overlap the Census and the matching; each SGM waits for its own mask (WaitForLineMask).
  // One thread (use_simd off or num_threads 1): computed here. One mask per line rect (line_rects_:
  // groups of overlapping coarse passes) when coarse-to-fine, the passes' and domains' masks are
  // parts of them; else one per domain.
  void StartLineMasks(const std::vector<SgmDomain>& domains);
  void WaitForLineMask(int mask, StageTimings* timings);
  // Census of the five images over their footprints (and of the coarse images), as independent
  // tasks. With BandLimitedCensus() the matching views' footprints are left to
  // CensusOfBandFootprints.
  void CensusOfViews(const std::array<std::vector<PixelRect>, 5>& footprints,
                     const std::array<std::vector<PixelRect>, 5>& coarse_footprints);
  // Coarse-to-fine without matching_upsampling: the fine pass of a domain samples the matching
  // views only at the planes of its bands, so their Census is computed per domain after its coarse
  // pass, over the footprint of those planes (a building's few metres of depth instead of the
  // whole depth range: at 960x540 the footprint of a 10 % box over the whole range is the whole of
  // the outer views).
  bool BandLimitedCensus() const {
    return !coarse_sweeps_.empty() && options_.matching_upsampling == 1;
  }
  // The matching views' Census over the footprints of domain `index`'s bands (bands_), skipping
  // what an earlier domain of the run computed (band_census_done_).
  void CensusOfBandFootprints(const SgmDomain& domain, int index);
  // Cost volume, SGM and WTA of one domain into dom_index_ / dom_conf_ (timings: cost, sgm, wta).
  void MatchDomain(const SgmDomain& domain, int index, StageTimings* timings);
  // The coarse-to-fine version: the domain's band offsets from the winners of its coarse pass
  // (coarse_index_ / coarse_conf_ of coarse_sweeps_[coarse]; timing: coarse), then band cost,
  // band SGM and band WTA.
  void MatchDomainBands(const SgmDomain& domain, int index, int coarse, StageTimings* timings);
  // A coarse pass: the exact sweep of its rect in the coarse images into coarse_index_ /
  // coarse_conf_ (timing: coarse).
  void MatchCoarse(int coarse, StageTimings* timings);
  // The LSD mask of domain `index` (rect-sized), or nullptr without the adaptive P2; when
  // coarse-to-fine, copied out of its coarse pass's mask.
  const std::uint8_t* DomainLineMask(const SgmDomain& domain, int index, int coarse);
  // Ray-plane depth of the domain's winners, fused into `out` (timings: depth, wta).
  void DepthAndFuse(const Camera& ref_cam, const SgmDomain& domain, int index, const DepthMaps& out,
                    StageTimings* timings);
  // Stage calls shared by the passes: SIMD kernels or the references (DepthOptions::use_simd).
  CostInput MakeCostInput(const std::array<Image<std::uint64_t>, 5>& census, const WarpTable& warps,
                          bool bilinear) const;
  // On options_.num_threads workers (the reference on one when use_simd is off).
  void ComputeCost(const CostInput& in, const PixelRect& rect, std::uint8_t* cost) const;
  // The same while the LSD thread may still run: all workers, those beyond the first joining
  // when it ends (at 960x540 the LSD outlasts the Census).
  void ComputeCostBesideLineMasks(const CostInput& in, const PixelRect& rect, std::uint8_t* cost);
  // Worker threads for a short stage that runs while the LSD thread may: one fewer while it
  // runs, so the LSD (the longest single task) keeps a core to itself.
  int ThreadsBesideLineMasks() const;
  SgmParams Penalties() const;
  // dom_index_, dom_conf_, dom_depth_ at the domain's size (kept when it matches).
  void ResizeDomainMaps(int width, int height);

  DepthOptions options_;
  std::array<ImageU8, 5> gray_;       // 0 = reference, 1..4 = matching 0..3
  std::array<ImageU8, 5> smooth_;     // pre-filtered gray images (valid inside the footprints)
  std::array<ImageU8, 5> upsampled_;  // matching_upsampling 2: the upsampled matching images
  std::array<Image<std::uint64_t>, 5> census_;  // valid inside the footprints
  std::vector<DomainSweep> sweeps_;             // per domain
  ScratchArray<std::uint8_t> cost_;
  ScratchArray<std::uint16_t> sum_;
  SgmScratch sgm_;
  std::vector<CoarseSweep> coarse_sweeps_;             // coarse-to-fine: the coarse passes
  std::vector<std::vector<std::uint8_t>> line_masks_;  // per line rect, or per domain
  std::vector<PixelRect> line_rects_;                  // coarse-to-fine: the rects of line_masks_
  std::vector<std::uint8_t> domain_mask_;              // DomainLineMask's copy
  std::array<std::vector<PixelRect>, 4> band_census_done_;  // CensusOfBandFootprints' rects
  ImageF32 dom_index_, dom_conf_, dom_depth_, pre_median_;
  // Coarse-to-fine: the coarse pass's images, cameras, Census, line mask and winners; the plane
  // bands of the domain's pixels.
  std::array<ImageU8, 5> coarse_gray_, coarse_smooth_;
  std::array<Camera, 5> coarse_cams_;
  std::array<Image<std::uint64_t>, 5> coarse_census_;
  std::vector<std::uint8_t> coarse_mask_;
  ImageF32 coarse_index_, coarse_conf_;
  PlaneBands bands_;
  // StartLineMasks' thread; the last member, so it is joined before the buffers it reads and
  // writes are destroyed.
  OrderedTasks line_tasks_;
};

std::array<Camera, 5> DepthEngineImpl::Preprocess(const Bundle& bundle) {
  std::array<Camera, 5> cams;
  for (int v = 0; v < 5; ++v) {
    const BundleView& view = v == 0 ? bundle.reference : bundle.matching[v - 1];
    const int w = ScaledSize(view.image.width, options_.scale);
    const int h = ScaledSize(view.image.height, options_.scale);
    cams[v] = view.camera.Resized(w, h);
    ToGrayResized(view.image, w, h, &gray_[v]);
    if (CoarseToFine()) {
      const int cw = CoarseSize(w), ch = CoarseSize(h);
      coarse_cams_[v] = cams[v].Resized(cw, ch);
      ToGrayResized(gray_[v].view(), cw, ch, &coarse_gray_[v]);
    }
  }
  return cams;
}

std::vector<PlaneSet> DepthEngineImpl::SweepSets(const DepthRange& range, DepthRange* swept) const {
  const DepthOptions& o = options_;
  if (o.roi_fine_step) {
    *swept = range;
    return o.plane_sets;
  }
  return PlaneSetsAtImageStep(o.plane_sets, DepthRange{o.min_depth, o.max_depth}, range,
                              2 * o.band_planes, 32, swept);
}

void DepthEngineImpl::PlanSweeps(const std::array<Camera, 5>& cams,
                                 const std::vector<SgmDomain>& domains,
                                 const std::vector<DepthRange>& roi_ranges) {
  const DepthOptions& o = options_;
  const DepthRange image{o.min_depth, o.max_depth};
  const std::vector<DepthRange> none;
  const std::vector<DepthRange>& ranges = o.per_roi_planes ? roi_ranges : none;
  sweeps_.resize(domains.size());
  for (std::size_t i = 0; i < domains.size(); ++i) {
    DomainSweep& s = sweeps_[i];
    s.sets = SweepSets(DomainRange(domains[i], ranges, image, &s.own_range), &s.range);
    s.planes = PlanesOf(o, s.sets, s.range);
    s.refinable = RefinablePlanes(s.planes);
    // With matching_upsampling the homographies map into the upsampled matching images.
    std::array<Camera, 4> views;
    for (int v = 0; v < 4; ++v) {
      const int f = o.matching_upsampling;
      views[v] = f == 1 ? cams[v + 1]
                        : cams[v + 1].Resized(f * cams[v + 1].width(), f * cams[v + 1].height());
    }
    BuildWarpTable(cams[0], views, s.planes, &s.warps);
  }
}

void DepthEngineImpl::PlanCoarseSweeps(const std::vector<SgmDomain>& domains, int width,
                                       int height) {
  coarse_sweeps_.clear();
  // An image whose coarse version is below coarse_min_size gives the coarse pass too little
  // context anywhere: the exact sweep runs.
  const int min_size = options_.coarse_min_size;
  if (!CoarseToFine() || CoarseSize(width) < min_size || CoarseSize(height) < min_size) return;
  std::vector<PixelRect> rects;
  for (const SgmDomain& d : domains) rects.push_back(d.rect);
  const std::array<Camera, 4> coarse_views = {coarse_cams_[1], coarse_cams_[2], coarse_cams_[3],
                                              coarse_cams_[4]};
  for (CoarseDomain& c : PlanCoarseDomains(rects, width, height, min_size / 2)) {
    CoarseSweep s;
    DepthRange u = sweeps_[c.domains.front()].range;
    for (const int i : c.domains) {
      u.min_depth = std::min(u.min_depth, sweeps_[i].range.min_depth);
      u.max_depth = std::max(u.max_depth, sweeps_[i].range.max_depth);
    }
    s.fine_sets = SweepSets(u, &s.range);
    s.sets = CoarsePlaneSets(s.fine_sets);
    s.planes = PlanesOf(options_, s.sets, s.range);
    s.refinable = RefinablePlanes(s.planes);
    BuildWarpTable(coarse_cams_[0], coarse_views, s.planes, &s.warps);
    s.line_rect = FineRect(c.rect, width, height);
    s.domain = std::move(c);
    coarse_sweeps_.push_back(std::move(s));
  }
  // One LSD mask per group of overlapping passes (MergeOverlappingRects): the LSD of a pixel is
  // then computed once, not once per pass that covers it.
  line_rects_.clear();
  for (const CoarseSweep& s : coarse_sweeps_) line_rects_.push_back(s.line_rect);
  MergeOverlappingRects(&line_rects_);
  for (CoarseSweep& s : coarse_sweeps_) {
    for (std::size_t m = 0; m < line_rects_.size(); ++m) {
      const PixelRect& r = line_rects_[m];
      if (r.x0 <= s.line_rect.x0 && r.y0 <= s.line_rect.y0 && r.x1 >= s.line_rect.x1 &&
          r.y1 >= s.line_rect.y1) {
        s.line_mask = static_cast<int>(m);
        s.line_rect = r;
        break;
      }
    }
  }
}

double DepthEngineImpl::PlannedCells(const std::vector<SgmDomain>& domains) const {
  double cells = 0;
  if (coarse_sweeps_.empty()) {
    for (std::size_t i = 0; i < domains.size(); ++i)
      cells += static_cast<double>(domains[i].rect.area()) * sweeps_[i].planes.size();
    return cells;
  }
  for (std::size_t c = 0; c < coarse_sweeps_.size(); ++c) {
    const CoarseSweep& s = coarse_sweeps_[c];
    cells += static_cast<double>(s.domain.rect.area()) * s.planes.size();
    for (const int i : s.domain.domains) {
      cells += static_cast<double>(domains[i].rect.area()) *
               DomainBandLimits(i, static_cast<int>(c)).min_planes;
    }
  }
  return cells;
}

std::vector<SgmDomain> DepthEngineImpl::PlanMatching(const std::array<Camera, 5>& cams,
                                                     const std::vector<Roi>& rois,
                                                     const std::vector<DepthRange>& roi_ranges,
                                                     int input_width, int input_height,
                                                     bool* whole_image) {
  const int w = cams[0].width(), h = cams[0].height();
  *whole_image = rois.empty();
  std::vector<SgmDomain> domains =
      PlanDomains(rois, input_width, input_height, w, h, options_.roi_margin);
  PlanSweeps(cams, domains, roi_ranges);
  PlanCoarseSweeps(domains, w, h);
  if (rois.empty()) return domains;
  const double selective = PlannedCells(domains);
  SgmDomain all{PixelRect{0, 0, w, h}, {}, {}};
  for (const SgmDomain& d : domains) {
    all.boxes.insert(all.boxes.end(), d.boxes.begin(), d.boxes.end());
    all.rois.insert(all.rois.end(), d.rois.begin(), d.rois.end());
  }
  // The boxes' plan is kept aside while the whole image's is made, and restored when it wins.
  std::vector<DomainSweep> box_sweeps = std::move(sweeps_);
  std::vector<CoarseSweep> box_coarse_sweeps = std::move(coarse_sweeps_);
  std::vector<PixelRect> box_line_rects = std::move(line_rects_);
  sweeps_.clear();  // moved-from: made empty before the whole image's plan fills them
  coarse_sweeps_.clear();
  line_rects_.clear();
  std::vector<SgmDomain> whole{all};
  PlanSweeps(cams, whole, {});  // the image's range: the planes of a full-image run
  PlanCoarseSweeps(whole, w, h);
  if (PlannedCells(whole) < selective) {
    *whole_image = true;
    return whole;
  }
  sweeps_ = std::move(box_sweeps);
  coarse_sweeps_ = std::move(box_coarse_sweeps);
  line_rects_ = std::move(box_line_rects);
  return domains;
}

std::array<std::vector<PixelRect>, 5> DepthEngineImpl::CensusFootprints(
    const std::vector<SgmDomain>& domains) {
  std::array<std::vector<PixelRect>, 5> rects;
  for (std::size_t i = 0; i < domains.size(); ++i) {
    rects[0].push_back(domains[i].rect);
    for (int v = 0; v < 4; ++v) {
      rects[v + 1].push_back(SampleFootprint(sweeps_[i].warps, v, domains[i].rect));
    }
  }
  for (auto& r : rects) MergeOverlappingRects(&r);
  return rects;
}

std::array<std::vector<PixelRect>, 5> DepthEngineImpl::CoarseCensusFootprints() const {
  std::array<std::vector<PixelRect>, 5> rects;
  for (const CoarseSweep& s : coarse_sweeps_) {
    rects[0].push_back(s.domain.rect);
    for (int v = 0; v < 4; ++v) rects[v + 1].push_back(SampleFootprint(s.warps, v, s.domain.rect));
  }
  for (auto& r : rects) MergeOverlappingRects(&r);
  return rects;
}

void DepthEngineImpl::StartLineMasks(const std::vector<SgmDomain>& domains) {
  const DepthOptions& o = options_;
  std::vector<PixelRect> rects;
  if (coarse_sweeps_.empty()) {
    for (const SgmDomain& d : domains) rects.push_back(d.rect);
  } else {
    rects = line_rects_;
  }
  line_masks_.resize(rects.size());
  const int n = o.lsd_adaptive_p2 ? static_cast<int>(rects.size()) : 0;
  const int threads = o.use_simd ? ResolveNumThreads(o.num_threads) : 1;
  line_tasks_.Start(
      n,
      [this, rects](int i) {
        LineMask(gray_[0].view(), rects[i], options_.lsd_min_length, options_.lsd_line_width,
                 &line_masks_[i]);
      },
      threads > 1);
}

void DepthEngineImpl::WaitForLineMask(int mask, StageTimings* timings) {
  Timer timer;
  line_tasks_.WaitFor(mask);
  timings->Add("census_lsd", timer.ElapsedMs());
}

void DepthEngineImpl::CensusOfViews(
    const std::array<std::vector<PixelRect>, 5>& footprints,
    const std::array<std::vector<PixelRect>, 5>& coarse_footprints) {
  const DepthOptions& o = options_;
  // Tasks 0..4: the five images; 5..9: the coarse images when coarse-to-fine.
  const int num_census = coarse_sweeps_.empty() ? 5 : 10;
  auto task = [&](int t) {
    if (t >= 5) {
      const int i = t - 5;
      CensusOfGrayInRects(coarse_gray_[i], o.census_prefilter_sigma, o.use_simd,
                          coarse_footprints[i], &coarse_smooth_[i], &coarse_census_[i]);
    } else {
      const int i = t;
      if (i > 0 && BandLimitedCensus()) return;
      if (i > 0 && o.matching_upsampling == 2) {
        UpsampledCensusInRects(gray_[i], o.census_prefilter_sigma, o.use_simd, footprints[i],
                               &smooth_[i], &upsampled_[i], &census_[i]);
      } else {
        CensusOfGrayInRects(gray_[i], o.census_prefilter_sigma, o.use_simd, footprints[i],
                            &smooth_[i], &census_[i]);
      }
    }
  };
  const int threads = o.use_simd ? ThreadsBesideLineMasks() : 1;
  ParallelFor(0, num_census, 1, threads, [&](int t0, int t1) {
    for (int t = t0; t < t1; ++t) task(t);
  });
}

void DepthEngineImpl::CensusOfBandFootprints(const SgmDomain& domain, int index) {
  const DepthOptions& o = options_;
  int lo = std::numeric_limits<int>::max(), hi = 0;
  for (std::size_t p = 0; p < bands_.first.size(); ++p) {
    lo = std::min<int>(lo, bands_.first[p]);
    hi = std::max<int>(hi, bands_.first[p] + bands_.count[p]);
  }
  std::array<PixelRect, 4> rects;
  for (int v = 0; v < 4; ++v) {
    rects[v] = SampleFootprint(sweeps_[index].warps, v, domain.rect, lo, hi);
    for (const PixelRect& done : band_census_done_[v]) {
      if (rects[v].x0 >= done.x0 && rects[v].y0 >= done.y0 && rects[v].x1 <= done.x1 &&
          rects[v].y1 <= done.y1)
        rects[v] = PixelRect{};
    }
    if (!rects[v].empty()) band_census_done_[v].push_back(rects[v]);
  }
  const int threads = o.use_simd ? ThreadsBesideLineMasks() : 1;
  ParallelFor(0, 4, 1, threads, [&](int v0, int v1) {
    for (int v = v0; v < v1; ++v) {
      if (rects[v].empty()) continue;
      CensusOfGrayInRects(gray_[v + 1], o.census_prefilter_sigma, o.use_simd, {rects[v]},
                          &smooth_[v + 1], &census_[v + 1]);
    }
  });
}

CostInput DepthEngineImpl::MakeCostInput(const std::array<Image<std::uint64_t>, 5>& census,
                                         const WarpTable& warps, bool bilinear) const {
  CostInput in;
  in.ref_census = census[0].view();
  for (int v = 0; v < 4; ++v) in.census[v] = census[v + 1].view();
  in.warps = &warps;
  in.bilinear = bilinear;
  return in;
}

int DepthEngineImpl::ThreadsBesideLineMasks() const {
  const int threads = ResolveNumThreads(options_.num_threads);
  return line_tasks_.Running() ? std::max(1, threads - 1) : threads;
}

void DepthEngineImpl::ComputeCost(const CostInput& in, const PixelRect& rect,
                                  std::uint8_t* cost) const {
  if (options_.use_simd) {
    CostVolume(in, rect, cost, ResolveNumThreads(options_.num_threads));
  } else {
    CostVolumeReference(in, rect, cost);
  }
}

void DepthEngineImpl::ComputeCostBesideLineMasks(const CostInput& in, const PixelRect& rect,
                                                 std::uint8_t* cost) {
  if (!options_.use_simd || !line_tasks_.Running()) {
    ComputeCost(in, rect, cost);
    return;
  }
  // The late workers wait until the LSD thread is idle (never throwing); WaitForLineMask then
  // gets the masks or the exception.
  CostVolume(in, rect, cost, ResolveNumThreads(options_.num_threads),
             [this] { line_tasks_.WaitUntilIdle(); });
}

void DepthEngineImpl::ResizeDomainMaps(int width, int height) {
  if (dom_index_.width() == width && dom_index_.height() == height) return;
  dom_index_.Reset(width, height);
  dom_conf_.Reset(width, height);
  dom_depth_.Reset(width, height);
}

// DepthOptions' penalties are in bits per view, the SGM kernels' in half-bits (stages.h).
SgmParams DepthEngineImpl::Penalties() const {
  return SgmParams{static_cast<int>(std::lround(2 * options_.p1)),
                   static_cast<int>(std::lround(2 * options_.p2))};
}

void DepthEngineImpl::MatchDomain(const SgmDomain& domain, int index, StageTimings* timings) {
  const DepthOptions& o = options_;
  const DomainSweep& sweep = sweeps_[index];
  const bool simd = o.use_simd;
  const int threads = ResolveNumThreads(o.num_threads);
  const PixelRect& rect = domain.rect;
  const int dw = rect.width(), dh = rect.height(), D = static_cast<int>(sweep.planes.size());
  const std::size_t volume = static_cast<std::size_t>(dw) * dh * D;
  std::uint8_t* cost = cost_.Get(volume);
  std::uint16_t* sum = sum_.Get(volume);
  Timer timer;
  ComputeCost(MakeCostInput(census_, sweep.warps, o.bilinear_sampling), rect, cost);
  timings->Add("cost", timer.ElapsedMs());

  WaitForLineMask(index, timings);
  timer.Restart();
  const std::uint8_t* mask = DomainLineMask(domain, index, -1);
  if (simd) {
    Sgm(cost, dw, dh, D, mask, Penalties(), sum, &sgm_, threads);
  } else {
    SgmReference(cost, dw, dh, D, mask, Penalties(), sum);
  }
  timings->Add("sgm", timer.ElapsedMs());

  timer.Restart();
  ResizeDomainMaps(dw, dh);
  const std::uint8_t* refinable = sweep.refinable.data();
  if (simd) {
    Wta(sum, dw, dh, D, refinable, o.refine, dom_index_.view(), dom_conf_.view(), threads);
  } else {
    WtaReference(sum, dw, dh, D, refinable, o.refine, dom_index_.view(), dom_conf_.view());
  }
  timings->Add("wta", timer.ElapsedMs());
}

void DepthEngineImpl::MatchCoarse(int coarse, StageTimings* timings) {
  const DepthOptions& o = options_;
  const CoarseSweep& sweep = coarse_sweeps_[coarse];
  const PixelRect& crect = sweep.domain.rect;
  const int threads = ResolveNumThreads(o.num_threads);
  const int cw = crect.width(), ch = crect.height();
  const int D = static_cast<int>(sweep.planes.size());
  const std::size_t volume = static_cast<std::size_t>(cw) * ch * D;
  Timer timer;
  std::uint8_t* cost = cost_.Get(volume);
  std::uint16_t* sum = sum_.Get(volume);
  // Nearest sampling at the coarse level: it only has to find the band.
  ComputeCostBesideLineMasks(MakeCostInput(coarse_census_, sweep.warps, false), crect, cost);
  // The coarse SGM uses the LSD mask too (without it Tsukuba bad-1 rises by a further 15 %).
  const std::uint8_t* mask = nullptr;
  if (o.lsd_adaptive_p2) {
    WaitForLineMask(sweep.line_mask, timings);
    CoarseLineMask(line_masks_[sweep.line_mask], sweep.line_rect, crect, &coarse_mask_);
    mask = coarse_mask_.data();
  }
  if (coarse_index_.width() != cw || coarse_index_.height() != ch) {
    coarse_index_.Reset(cw, ch);
    coarse_conf_.Reset(cw, ch);
  }
  const std::uint8_t* refinable = sweep.refinable.data();
  if (o.use_simd) {
    Sgm(cost, cw, ch, D, mask, Penalties(), sum, &sgm_, threads);
    Wta(sum, cw, ch, D, refinable, true, coarse_index_.view(), coarse_conf_.view(), threads);
  } else {
    SgmReference(cost, cw, ch, D, mask, Penalties(), sum);
    WtaReference(sum, cw, ch, D, refinable, true, coarse_index_.view(), coarse_conf_.view());
  }
  timings->Add("coarse", timer.ElapsedMs());
}

const std::uint8_t* DepthEngineImpl::DomainLineMask(const SgmDomain& domain, int index,
                                                    int coarse) {
  if (!options_.lsd_adaptive_p2) return nullptr;
  if (coarse < 0) return line_masks_[index].data();
  const PixelRect& from = coarse_sweeps_[coarse].line_rect;
  const PixelRect& r = domain.rect;
  const std::vector<std::uint8_t>& mask = line_masks_[coarse_sweeps_[coarse].line_mask];
  if (r == from) return mask.data();
  domain_mask_.resize(static_cast<std::size_t>(r.width()) * r.height());
  for (int y = r.y0; y < r.y1; ++y) {
    const std::uint8_t* src =
        mask.data() + static_cast<std::size_t>(y - from.y0) * from.width() + (r.x0 - from.x0);
    std::copy_n(src, r.width(),
                domain_mask_.data() + static_cast<std::size_t>(y - r.y0) * r.width());
  }
  return domain_mask_.data();
}

BandLimits DepthEngineImpl::DomainBandLimits(int index, int coarse) const {
  const DepthOptions& o = options_;
  const DomainSweep& sweep = sweeps_[index];
  const int D = static_cast<int>(sweep.planes.size());
  // The band widths are set for planes at the image sweep's step. A domain sweeping a range of
  // its own with all planes (roi_fine_step) has finer steps than the pixels resolve, and a
  // coarse pass over a wider range than the domain's coarser ones: its bands widen by the ratio
  // of the steps, so they span the same depths.
  const CoarseSweep& c = coarse_sweeps_[coarse];
  const double ratio = std::max(InverseDepthStep(c.range, c.fine_sets),
                                InverseDepthStep({o.min_depth, o.max_depth}, o.plane_sets)) /
                       InverseDepthStep(sweep.range, sweep.sets);
  const auto widened = [&](int planes) {
    // (less a rounding tolerance: equal steps computed over different ranges differ in the last
    // bits, and 16 * 1.0000001 must stay 16)
    const double wide = std::ceil(planes * std::max(1.0, ratio) - 1e-6);
    return std::min(D, (static_cast<int>(wide) + 15) / 16 * 16);
  };
  BandLimits limits;
  limits.min_planes = widened(o.band_planes);
  limits.max_planes = widened(o.max_band_planes);
  limits.ambiguous_planes = widened(o.ambiguous_band_planes);
  return limits;
}

void DepthEngineImpl::MatchDomainBands(const SgmDomain& domain, int index, int coarse,
                                       StageTimings* timings) {
  const DepthOptions& o = options_;
  const DomainSweep& sweep = sweeps_[index];
  const CoarseSweep& coarse_sweep = coarse_sweeps_[coarse];
  const int threads = ResolveNumThreads(o.num_threads);
  const PixelRect& rect = domain.rect;
  const int dw = rect.width(), dh = rect.height();
  const int D = static_cast<int>(sweep.planes.size());
  Timer timer;
  // The coarse cells of the domain and one around them (the 3x3 spans of its border cells).
  const PixelRect& crect = coarse_sweep.domain.rect;
  const PixelRect own = CoarseRect(rect, coarse_gray_[0].width(), coarse_gray_[0].height());
  const PixelRect cells{std::max(crect.x0, own.x0 - 1), std::max(crect.y0, own.y0 - 1),
                        std::min(crect.x1, own.x1 + 1), std::min(crect.y1, own.y1 + 1)};
  auto part = [&](const ImageF32& map) {
    return ImageView<const float>(map.view().Row(cells.y0 - crect.y0) + (cells.x0 - crect.x0),
                                  cells.width(), cells.height(), 1, map.view().stride);
  };
  MakePlaneBands(part(coarse_index_), part(coarse_conf_), cells, rect,
                 CoarseToFineIndex(coarse_sweep.sets, coarse_sweep.range, sweep.sets, sweep.range),
                 DomainBandLimits(index, coarse), D, &bands_);
  timings->Add("coarse", timer.ElapsedMs());
  if (BandLimitedCensus()) {
    timer.Restart();
    CensusOfBandFootprints(domain, index);
    timings->Add("census_lsd", timer.ElapsedMs());
  }

  timer.Restart();
  std::uint8_t* cost = cost_.Get(bands_.total);
  std::uint16_t* sum = sum_.Get(bands_.total);
  CostInput in = MakeCostInput(census_, sweep.warps, o.bilinear_sampling);
  in.bands = &bands_;
  ComputeCost(in, rect, cost);
  timings->Add("cost", timer.ElapsedMs());

  WaitForLineMask(coarse_sweep.line_mask, timings);
  timer.Restart();
  const std::uint8_t* mask = DomainLineMask(domain, index, coarse);
  if (o.use_simd) {
    SgmBand(cost, bands_, dw, dh, mask, Penalties(), sum, &sgm_, threads);
  } else {
    SgmBandReference(cost, bands_, dw, dh, mask, Penalties(), sum);
  }
  timings->Add("sgm", timer.ElapsedMs());

  timer.Restart();
  ResizeDomainMaps(dw, dh);
  if (o.use_simd) {
    WtaBand(sum, bands_, dw, dh, sweep.refinable.data(), o.refine, dom_index_.view(),
            dom_conf_.view(), threads);
  } else {
    WtaBandReference(sum, bands_, dw, dh, sweep.refinable.data(), o.refine, dom_index_.view(),
                     dom_conf_.view());
  }
  timings->Add("wta", timer.ElapsedMs());
}

void DepthEngineImpl::DepthAndFuse(const Camera& ref_cam, const SgmDomain& domain, int index,
                                   const DepthMaps& out, StageTimings* timings) {
  const DepthOptions& o = options_;
  Timer timer;
  DomainPlaneIndexToDepth(ref_cam, sweeps_[index].planes, o.min_confidence, domain.rect,
                          dom_index_.view(), dom_conf_.view(), dom_depth_.view(),
                          o.use_simd ? ResolveNumThreads(o.num_threads) : 1);
  timings->Add("depth", timer.ElapsedMs());
  timer.Restart();
  FuseDomain(domain, {dom_index_.view(), dom_conf_.view(), dom_depth_.view()}, out);
  timings->Add("wta", timer.ElapsedMs());  // the fusion counts as part of WTA
}

// The bounding rect of the domains' boxes (empty without any).
PixelRect BoxesBoundingRect(const std::vector<SgmDomain>& domains) {
  PixelRect r;
  for (const SgmDomain& d : domains)
    for (const PixelRect& b : d.boxes) {
      if (b.empty()) continue;
      r = r.empty() ? b
                    : PixelRect{std::min(r.x0, b.x0), std::min(r.y0, b.y0), std::max(r.x1, b.x1),
                                std::max(r.y1, b.y1)};
    }
  return r;
}

// Pixels no domain reached (confidence -1) become confidence 0, depth 0; returns the number of
// covered pixels.
long long FinishFusion(ImageView<float> confidence) {
  long long covered = 0;
  for (int y = 0; y < confidence.height; ++y) {
    for (int x = 0; x < confidence.width; ++x) {
      float& c = confidence(x, y);
      if (c < 0.0f) {
        c = 0.0f;
      } else {
        ++covered;
      }
    }
  }
  return covered;
}

DepthResult DepthEngineImpl::Run(const Bundle& bundle, const std::vector<Roi>& rois,
                                 const std::vector<DepthRange>& roi_ranges) {
  const DepthOptions& o = options_;
  DepthResult result;
  Timer timer;

  // Inputs: five images with cameras of their size, boxes inside the reference image.
  CheckView(bundle.reference, "reference");
  for (const BundleView& m : bundle.matching) CheckView(m, "matching");
  const int W = bundle.reference.image.width, H = bundle.reference.image.height;
  ValidateRois(rois, W, H, "rois");
  CheckRoiRanges(roi_ranges, rois.size());

  // 1. Gray images and cameras at processing scale (once a failed run's LSD thread, which reads
  //    the reference image, is idle).
  line_tasks_.WaitUntilIdle();
  const std::array<Camera, 5> cams = Preprocess(bundle);
  const Camera& ref_cam = cams[0];
  const int w = ref_cam.width(), h = ref_cam.height();
  result.camera = ref_cam;
  result.timings.Add("preprocess", timer.ElapsedMs());

  // 2. SGM domains (the full image, the RoI boxes grown by roi_margin and merged, or the whole
  //    image with the boxes when it matches fewer cells) and the sweep of each: depth range,
  //    planes and homographies into the matching views.
  const std::vector<SgmDomain> domains =
      PlanMatching(cams, rois, roi_ranges, W, H, &result.matched_whole_image);
  if (!rois.empty()) {
    result.roi_sweeps.assign(rois.size(), RoiSweep{});
    for (std::size_t i = 0; i < domains.size(); ++i)
      for (const int r : domains[i].rois)
        result.roi_sweeps[r] = DescribeSweep(sweeps_[i], static_cast<int>(i));
  }

  // 3. LSD masks of the domains (on their own thread until the first SGM), Census of the five
  //    images over the footprints of the sweeps.
  timer.Restart();
  for (auto& done : band_census_done_) done.clear();
  StartLineMasks(domains);
  CensusOfViews(CensusFootprints(domains), CoarseCensusFootprints());
  result.timings.Add("census_lsd", timer.ElapsedMs());

  // 4. Per domain: matching cost, SGM, WTA, ray-plane depth with the domain's planes; fused
  //    into the output maps. Coarse-to-fine: per coarse pass, then per domain it holds.
  result.plane_index.Reset(w, h);
  result.plane_index.Fill(-1.0f);
  result.confidence.Reset(w, h);
  result.confidence.Fill(-1.0f);  // -1 = no domain yet
  if (pre_median_.width() != w || pre_median_.height() != h) pre_median_.Reset(w, h);
  pre_median_.Fill(0.0f);
  const DepthMaps out{result.plane_index.view(), result.confidence.view(), pre_median_.view()};
  if (coarse_sweeps_.empty()) {
    for (std::size_t i = 0; i < domains.size(); ++i) {
      MatchDomain(domains[i], static_cast<int>(i), &result.timings);
      DepthAndFuse(ref_cam, domains[i], static_cast<int>(i), out, &result.timings);
    }
  }
  for (std::size_t c = 0; c < coarse_sweeps_.size(); ++c) {
    MatchCoarse(static_cast<int>(c), &result.timings);
    for (const int i : coarse_sweeps_[c].domain.domains) {
      MatchDomainBands(domains[i], i, static_cast<int>(c), &result.timings);
      DepthAndFuse(ref_cam, domains[i], i, out, &result.timings);
    }
  }
  line_tasks_.WaitForAll();  // every mask was consumed; this only rethrows a failure
  const long long covered = FinishFusion(result.confidence.view());
  result.roi_area_share = static_cast<double>(covered) / (static_cast<double>(w) * h);

  // 5. 3x3 median, over the boxes' bounding rect: only box pixels have a depth, the median keeps
  //    an invalid pixel invalid (depth 0, as Reset leaves it), and the pixels beyond the rect that
  //    its windows miss are invalid, so the result equals the whole image's median.
  timer.Restart();
  result.depth.Reset(w, h);
  const PixelRect m = BoxesBoundingRect(domains);
  const ImageView<const float> in(pre_median_.view().Row(m.y0) + m.x0, m.width(), m.height(), 1,
                                  pre_median_.view().stride);
  const ImageView<float> depth_out(result.depth.view().Row(m.y0) + m.x0, m.width(), m.height(), 1,
                                   result.depth.view().stride);
  if (!o.median) {
    for (int y = 0; y < h; ++y) std::copy_n(pre_median_.Row(y), w, result.depth.Row(y));
  } else if (!m.empty() && o.use_simd) {
    Median3x3(in, depth_out, ResolveNumThreads(o.num_threads));
  } else if (!m.empty()) {
    Median3x3Reference(in, depth_out);
  }
  result.timings.Add("median", timer.ElapsedMs());
  return result;
}

}  // namespace

std::vector<SweepPlane> MakeSweepPlanes(const DepthOptions& options) {
  return MakeSweepPlanes(options, DepthRange{options.min_depth, options.max_depth});
}

std::vector<SweepPlane> MakeSweepPlanes(const DepthOptions& options, const DepthRange& range) {
  std::vector<SweepPlane> planes;
  for (std::size_t s = 0; s < options.plane_sets.size(); ++s) {
    const PlaneSet& set = options.plane_sets[s];
    Eigen::Vector3d n(set.normal[0], set.normal[1], set.normal[2]);
    n.normalize();
    // d(z) = -z n^T (0, 0, 1): the plane through the principal-ray point at depth z.
    const double inv_near = 1.0 / (-range.min_depth * n.z());
    const double inv_far = 1.0 / (-range.max_depth * n.z());
    const int N = set.num_planes;
    for (int i = 0; i < N; ++i) {
      const double t = N > 1 ? static_cast<double>(i) / (N - 1) : 0.0;
      planes.push_back(
          SweepPlane{n, 1.0 / (inv_near + t * (inv_far - inv_near)), static_cast<int>(s)});
    }
  }
  return planes;
}

namespace {

void CheckRangeParameters(double low_percentile, double high_percentile, double margin) {
  SKYSWEEP_REQUIRE(low_percentile >= 0 && high_percentile <= 100 &&
                   low_percentile < high_percentile)
      << "depth range percentiles [" << low_percentile << ", " << high_percentile
      << "] must satisfy 0 <= low < high <= 100";
  SKYSWEEP_REQUIRE(margin >= 0 && margin < 1)
      << "depth range margin " << margin << " must be in [0, 1)";
}

// z-depths (camera frame) of the points in front of `camera` that project into `box` (pixels).
std::vector<double> DepthsInBox(const Camera& camera, const std::vector<Eigen::Vector3d>& points,
                                const Roi& box) {
  std::vector<double> z;
  for (const Eigen::Vector3d& X : points) {
    const Eigen::Vector3d xc = camera.WorldToCamera(X);
    if (!(xc.z() > 0) || !xc.allFinite()) continue;
    const auto px = camera.Project(X);
    if (!px || !camera.InImage(*px)) continue;
    if (!((*px).x() >= box.x0 && (*px).x() < box.x1 && (*px).y() >= box.y0 && (*px).y() < box.y1)) {
      continue;
    }
    z.push_back(xc.z());
  }
  return z;
}

// [low, high] percentiles of `z` (>= 1 value) widened by the relative margin.
DepthRange PercentileRange(std::vector<double> z, double low_percentile, double high_percentile,
                           double margin) {
  std::sort(z.begin(), z.end());
  auto pct = [&](double p) {
    const double pos = p / 100.0 * (z.size() - 1);
    const std::size_t i = static_cast<std::size_t>(std::floor(pos));
    const double f = pos - i;
    return i + 1 < z.size() ? z[i] * (1 - f) + z[i + 1] * f : z[i];
  };
  DepthRange r;
  r.min_depth = pct(low_percentile) * (1 - margin);
  r.max_depth = pct(high_percentile) * (1 + margin);
  if (!(r.max_depth > r.min_depth)) r.max_depth = r.min_depth * 1.01 + 1e-6;
  return r;
}

}  // namespace

DepthRange DepthRangeFromPoints(const Camera& camera, const std::vector<Eigen::Vector3d>& points,
                                double low_percentile, double high_percentile, double margin) {
  CheckRangeParameters(low_percentile, high_percentile, margin);
  const Roi whole{0, 0, static_cast<double>(camera.width()), static_cast<double>(camera.height())};
  std::vector<double> z = DepthsInBox(camera, points, whole);
  SKYSWEEP_REQUIRE(z.size() >= 8)
      << "only " << z.size() << " of " << points.size()
      << " sparse points lie in front of the camera and inside its image (need >= 8 to derive a "
         "depth range)";
  return PercentileRange(std::move(z), low_percentile, high_percentile, margin);
}

std::vector<DepthRange> RoiDepthRangesFromPoints(const Camera& camera, const std::vector<Roi>& rois,
                                                 const std::vector<Eigen::Vector3d>& points,
                                                 int min_points, double low_percentile,
                                                 double high_percentile, double margin) {
  CheckRangeParameters(low_percentile, high_percentile, margin);
  SKYSWEEP_REQUIRE(min_points >= 8) << "min_points = " << min_points << " must be >= 8";
  std::vector<DepthRange> ranges;
  for (const Roi& box : rois) {
    std::vector<double> z = DepthsInBox(camera, points, box);
    ranges.push_back(static_cast<int>(z.size()) >= min_points
                         ? PercentileRange(std::move(z), low_percentile, high_percentile, margin)
                         : DepthRange{});
  }
  return ranges;
}

std::unique_ptr<DepthEngine> DepthEngine::Create(const DepthOptions& options) {
  ThrowIfInvalid(options.Validate());
  return std::make_unique<DepthEngineImpl>(options);
}

DepthResult EstimateDepth(const Bundle& bundle, const std::vector<Roi>& rois,
                          const DepthOptions& options, const std::vector<DepthRange>& roi_ranges) {
  return DepthEngine::Create(options)->Run(bundle, rois, roi_ranges);
}

const char* ActiveSimdLevel() {
  switch (SimdLevel()) {
    case 2:
      return "avx512";
    case 1:
      return "avx2";
    default:
      return "scalar";
  }
}

}  // namespace skysweep::depth
