// The selective plane-sweep depth engine (Ruf, Thiel & Weinmann, ISPRS 2018, Sec. 3.2): runs the
// stages of stages.h per SGM domain (the full image, or each RoI box) and fuses the domains.
// Deviations: warping is fused with matching and only evaluated inside the domains; overlapping
// boxes are resolved per pixel by the higher confidence.
#include "skysweep/depth/depth_engine.h"

#include <algorithm>
#include <cmath>

#include "depth/depth_conversion.h"
#include "depth/domains.h"
#include "depth/line_mask.h"
#include "depth/preprocess.h"
#include "depth/stages.h"
#include "depth/warp_table.h"
#include "skysweep/core/error.h"
#include "skysweep/core/parallel.h"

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

class DepthEngineImpl final : public DepthEngine {
 public:
  explicit DepthEngineImpl(const DepthOptions& options) : options_(options) {}
  const DepthOptions& options() const override { return options_; }
  void SetDepthRange(double min_depth, double max_depth) override {
    DepthOptions o = options_;
    o.min_depth = min_depth;
    o.max_depth = max_depth;
    const std::string error = o.Validate();
    SKYSWEEP_REQUIRE(error.empty()) << "depth options: " << error;
    options_ = o;
  }
  DepthResult Run(const Bundle& bundle, const std::vector<Roi>& rois) override;
  std::size_t ScratchBytes() const override {
    std::size_t b = cost_.size() + 2 * sum_.size() + 2 * sgm_.buffer.size() + 2 * sgm_.sum_b.size();
    for (const auto& m : line_masks_) b += m.capacity();
    for (const auto& c : census_) b += 8 * c.stride() * c.height();
    for (const auto& g : gray_) b += g.stride() * g.height();
    return b;
  }

 private:
  // Gray images at processing scale into gray_; returns their cameras (0 = reference).
  std::array<Camera, 5> Preprocess(const Bundle& bundle);
  // Census of the five images and the LSD masks of the domains, as independent tasks (LSD is
  // single-threaded; running it beside the Census keeps all cores busy).
  void CensusAndLineMasks(const std::vector<SgmDomain>& domains);
  // Cost volume, SGM and WTA of one domain into dom_index_ / dom_conf_ (timings: cost, sgm, wta).
  void MatchDomain(const SgmDomain& domain, int index, int num_planes,
                   const std::vector<std::uint8_t>& refinable, StageTimings* timings);

  DepthOptions options_;
  std::array<ImageU8, 5> gray_;    // 0 = reference, 1..4 = matching 0..3
  std::array<ImageU8, 5> smooth_;  // pre-filtered gray images
  std::array<Image<std::uint64_t>, 5> census_;
  WarpTable warps_;
  ScratchArray<std::uint8_t> cost_;
  ScratchArray<std::uint16_t> sum_;
  SgmScratch sgm_;
  std::vector<std::vector<std::uint8_t>> line_masks_;  // per domain
  ImageF32 dom_index_, dom_conf_, pre_median_;
};

std::array<Camera, 5> DepthEngineImpl::Preprocess(const Bundle& bundle) {
  std::array<Camera, 5> cams;
  for (int v = 0; v < 5; ++v) {
    const BundleView& view = v == 0 ? bundle.reference : bundle.matching[v - 1];
    const int w = ScaledSize(view.image.width, options_.scale);
    const int h = ScaledSize(view.image.height, options_.scale);
    cams[v] = view.camera.Resized(w, h);
    ToGrayResized(view.image, w, h, &gray_[v]);
  }
  return cams;
}

void DepthEngineImpl::CensusAndLineMasks(const std::vector<SgmDomain>& domains) {
  const DepthOptions& o = options_;
  line_masks_.resize(domains.size());
  // Tasks [0, num_lsd): LSD of each domain (the longest, scheduled first), then the 5 Census.
  const int num_lsd = static_cast<int>(o.lsd_adaptive_p2 ? domains.size() : 0);
  auto task = [&](int t) {
    if (t < num_lsd) {
      LineMask(gray_[0].view(), domains[t].rect, o.lsd_min_length, o.lsd_line_width,
               &line_masks_[t]);
    } else {
      const int i = t - num_lsd;
      CensusOfGray(gray_[i], o.census_prefilter_sigma, o.use_simd, &smooth_[i], &census_[i]);
    }
  };
  const int threads = o.use_simd ? ResolveNumThreads(o.num_threads) : 1;
  ParallelFor(0, num_lsd + 5, 1, threads, [&](int t0, int t1) {
    for (int t = t0; t < t1; ++t) task(t);
  });
}

void DepthEngineImpl::MatchDomain(const SgmDomain& domain, int index, int num_planes,
                                  const std::vector<std::uint8_t>& refinable,
                                  StageTimings* timings) {
  const DepthOptions& o = options_;
  const bool simd = o.use_simd;
  const int threads = ResolveNumThreads(o.num_threads);
  const PixelRect& rect = domain.rect;
  const int dw = rect.width(), dh = rect.height(), D = num_planes;
  const std::size_t volume = static_cast<std::size_t>(dw) * dh * D;
  std::uint8_t* cost = cost_.Get(volume);
  std::uint16_t* sum = sum_.Get(volume);
  Timer timer;

  CostInput in;
  in.ref_census = census_[0].view();
  for (int v = 0; v < 4; ++v) in.census[v] = census_[v + 1].view();
  in.warps = &warps_;
  if (simd) {
    CostVolume(in, rect, cost, threads);
  } else {
    CostVolumeReference(in, rect, cost);
  }
  timings->Add("cost", timer.ElapsedMs());

  timer.Restart();
  const std::uint8_t* mask = o.lsd_adaptive_p2 ? line_masks_[index].data() : nullptr;
  // DepthOptions' penalties are in bits per view, the SGM kernels' in half-bits (stages.h).
  const SgmParams params{static_cast<int>(std::lround(2 * o.p1)),
                         static_cast<int>(std::lround(2 * o.p2))};
  if (simd) {
    Sgm(cost, dw, dh, D, mask, params, sum, &sgm_, threads);
  } else {
    SgmReference(cost, dw, dh, D, mask, params, sum);
  }
  timings->Add("sgm", timer.ElapsedMs());

  timer.Restart();
  if (dom_index_.width() != dw || dom_index_.height() != dh) {
    dom_index_.Reset(dw, dh);
    dom_conf_.Reset(dw, dh);
  }
  if (simd) {
    Wta(sum, dw, dh, D, refinable.data(), o.refine, dom_index_.view(), dom_conf_.view(), threads);
  } else {
    WtaReference(sum, dw, dh, D, refinable.data(), o.refine, dom_index_.view(), dom_conf_.view());
  }
  timings->Add("wta", timer.ElapsedMs());
}

DepthResult DepthEngineImpl::Run(const Bundle& bundle, const std::vector<Roi>& rois) {
  const DepthOptions& o = options_;
  DepthResult result;
  Timer timer;

  // Inputs: five images with cameras of their size, boxes inside the reference image.
  CheckView(bundle.reference, "reference");
  for (const BundleView& m : bundle.matching) CheckView(m, "matching");
  const int W = bundle.reference.image.width, H = bundle.reference.image.height;
  ValidateRois(rois, W, H, "rois");

  // 1. Gray images and cameras at processing scale.
  const std::array<Camera, 5> cams = Preprocess(bundle);
  const Camera& ref_cam = cams[0];
  const int w = ref_cam.width(), h = ref_cam.height();
  result.camera = ref_cam;
  result.timings.Add("preprocess", timer.ElapsedMs());

  // 2. SGM domains: the full image, or the RoI boxes grown by roi_margin and merged.
  const std::vector<SgmDomain> domains = PlanDomains(rois, W, H, w, h, o.roi_margin);

  // 3. Census of the five images and the LSD line masks of the domains.
  timer.Restart();
  CensusAndLineMasks(domains);
  result.timings.Add("census_lsd", timer.ElapsedMs());

  // 4. Sweep planes and their homographies into the matching views.
  const std::vector<SweepPlane> planes = MakeSweepPlanes(ref_cam, o);
  const int D = static_cast<int>(planes.size());
  BuildWarpTable(ref_cam, {cams[1], cams[2], cams[3], cams[4]}, planes, &warps_);
  const std::vector<std::uint8_t> refinable = RefinablePlanes(planes);

  // 5. Per domain: matching cost, SGM, WTA; fused into the output maps.
  result.plane_index.Reset(w, h);
  result.plane_index.Fill(-1.0f);
  result.confidence.Reset(w, h);
  result.confidence.Fill(-1.0f);  // -1 = no domain yet (set to 0 by the depth conversion)
  for (std::size_t i = 0; i < domains.size(); ++i) {
    MatchDomain(domains[i], static_cast<int>(i), D, refinable, &result.timings);
    timer.Restart();
    FuseDomain(domains[i], dom_index_.view(), dom_conf_.view(), result.plane_index.view(),
               result.confidence.view());
    result.timings.Add("wta", timer.ElapsedMs());  // the fusion counts as part of WTA
  }

  // 6. Depth by ray-plane intersection.
  timer.Restart();
  if (pre_median_.width() != w || pre_median_.height() != h) pre_median_.Reset(w, h);
  const long long covered =
      PlaneIndexToDepth(ref_cam, planes, o.min_confidence, result.plane_index.view(),
                        result.confidence.view(), pre_median_.view());
  result.roi_area_share = static_cast<double>(covered) / (static_cast<double>(w) * h);
  result.timings.Add("depth", timer.ElapsedMs());

  // 7. 3x3 median.
  timer.Restart();
  result.depth.Reset(w, h);
  if (!o.median) {
    for (int y = 0; y < h; ++y) std::copy_n(pre_median_.Row(y), w, result.depth.Row(y));
  } else if (o.use_simd) {
    Median3x3(pre_median_.view(), result.depth.view(), ResolveNumThreads(o.num_threads));
  } else {
    Median3x3Reference(pre_median_.view(), result.depth.view());
  }
  result.timings.Add("median", timer.ElapsedMs());
  return result;
}

}  // namespace

std::vector<SweepPlane> MakeSweepPlanes(const Camera& reference, const DepthOptions& options) {
  (void)reference;  // the principal ray is (0, 0, 1) in the reference frame for any K
  std::vector<SweepPlane> planes;
  for (std::size_t s = 0; s < options.plane_sets.size(); ++s) {
    const PlaneSet& set = options.plane_sets[s];
    Eigen::Vector3d n(set.normal[0], set.normal[1], set.normal[2]);
    n.normalize();
    // d(z) = -z n^T (0, 0, 1): the plane through the principal-ray point at depth z.
    const double inv_near = 1.0 / (-options.min_depth * n.z());
    const double inv_far = 1.0 / (-options.max_depth * n.z());
    const int N = set.num_planes;
    for (int i = 0; i < N; ++i) {
      const double t = N > 1 ? static_cast<double>(i) / (N - 1) : 0.0;
      planes.push_back(
          SweepPlane{n, 1.0 / (inv_near + t * (inv_far - inv_near)), static_cast<int>(s)});
    }
  }
  return planes;
}

DepthRange DepthRangeFromPoints(const Camera& camera, const std::vector<Eigen::Vector3d>& points,
                                double low_percentile, double high_percentile, double margin) {
  SKYSWEEP_REQUIRE(low_percentile >= 0 && high_percentile <= 100 &&
                   low_percentile < high_percentile)
      << "depth range percentiles [" << low_percentile << ", " << high_percentile
      << "] must satisfy 0 <= low < high <= 100";
  SKYSWEEP_REQUIRE(margin >= 0 && margin < 1)
      << "depth range margin " << margin << " must be in [0, 1)";
  std::vector<double> z;
  for (const Eigen::Vector3d& X : points) {
    const Eigen::Vector3d xc = camera.WorldToCamera(X);
    if (!(xc.z() > 0) || !xc.allFinite()) continue;
    const auto px = camera.Project(X);
    if (!px || !camera.InImage(*px)) continue;
    z.push_back(xc.z());
  }
  SKYSWEEP_REQUIRE(z.size() >= 8)
      << "only " << z.size() << " of " << points.size()
      << " sparse points lie in front of the camera and inside its image (need >= 8 to derive a "
         "depth range; set min_depth and max_depth)";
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

std::unique_ptr<DepthEngine> DepthEngine::Create(const DepthOptions& options) {
  const std::string error = options.Validate();
  SKYSWEEP_REQUIRE(error.empty()) << "depth options: " << error;
  return std::make_unique<DepthEngineImpl>(options);
}

DepthResult EstimateDepth(const Bundle& bundle, const std::vector<Roi>& rois,
                          const DepthOptions& options) {
  return DepthEngine::Create(options)->Run(bundle, rois);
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
