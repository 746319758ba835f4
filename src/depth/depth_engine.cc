// The selective plane-sweep depth engine (Ruf, Thiel & Weinmann, ISPRS 2018, Sec. 3.2): runs the
// stages of stages.h per SGM domain (the full image, or each RoI box) and fuses the domains.
// Deviations: warping is fused with matching and only evaluated inside the domains; overlapping
// boxes are resolved per pixel by the higher confidence.
#include "skysweep/depth/depth_engine.h"

#include <algorithm>
#include <cmath>
#include <opencv2/imgproc.hpp>

#include "depth/stages.h"
#include "skysweep/core/error.h"
#include "skysweep/core/logging.h"
#include "skysweep/core/parallel.h"

namespace skysweep::depth {
namespace {

// Overlapping SGM domains are merged into their bounding rectangle when that rectangle is not
// much larger than the area they cover together (<= kDomainMergeSlack x the union of the two),
// repeatedly until no pair qualifies. Merging removes the duplicated matching and SGM work of
// overlapping boxes (clusters of detections on a town are common) and gives the paths of the
// merged boxes the context of their neighbours; boxes that merely touch diagonally stay apart.
constexpr double kDomainMergeSlack = 1.3;

long long Area(const PixelRect& r) { return r.area(); }
PixelRect Bounding(const PixelRect& a, const PixelRect& b) {
  return {std::min(a.x0, b.x0), std::min(a.y0, b.y0), std::max(a.x1, b.x1), std::max(a.y1, b.y1)};
}
PixelRect Overlap(const PixelRect& a, const PixelRect& b) {
  return {std::max(a.x0, b.x0), std::max(a.y0, b.y0), std::min(a.x1, b.x1), std::min(a.y1, b.y1)};
}

void MergeOverlappingDomains(std::vector<PixelRect>* domains,
                             std::vector<std::vector<PixelRect>>* boxes) {
  bool merged = true;
  while (merged) {
    merged = false;
    for (std::size_t i = 0; i < domains->size() && !merged; ++i) {
      for (std::size_t j = i + 1; j < domains->size() && !merged; ++j) {
        const PixelRect& a = (*domains)[i];
        const PixelRect& b = (*domains)[j];
        const PixelRect inter = Overlap(a, b);
        if (inter.empty()) continue;
        const PixelRect bound = Bounding(a, b);
        const long long covered = Area(a) + Area(b) - Area(inter);
        if (Area(bound) > kDomainMergeSlack * covered) continue;
        (*domains)[i] = bound;
        auto& into = (*boxes)[i];
        into.insert(into.end(), (*boxes)[j].begin(), (*boxes)[j].end());
        domains->erase(domains->begin() + j);
        boxes->erase(boxes->begin() + j);
        merged = true;
      }
    }
  }
}

cv::Mat MatHeader(ImageView<const std::uint8_t> v) {
  return cv::Mat(v.height, v.width, CV_8UC(v.channels), const_cast<std::uint8_t*>(v.data),
                 static_cast<std::size_t>(v.stride));
}

// Gray image of `view` resized to w x h (area interpolation when shrinking).
void ToGrayResized(const BundleView& view, int w, int h, ImageU8* out) {
  const cv::Mat src = MatHeader(view.image.view());
  cv::Mat gray;
  if (src.channels() == 3) {
    cv::cvtColor(src, gray, cv::COLOR_RGB2GRAY);
  } else if (src.channels() == 4) {
    cv::cvtColor(src, gray, cv::COLOR_RGBA2GRAY);
  } else {
    gray = src;
  }
  if (out->width() != w || out->height() != h) out->Reset(w, h);
  cv::Mat dst(h, w, CV_8UC1, out->data(), static_cast<std::size_t>(out->stride()));
  if (gray.cols == w && gray.rows == h) {
    gray.copyTo(dst);
  } else {
    const bool shrink = w < gray.cols || h < gray.rows;
    cv::resize(gray, dst, cv::Size(w, h), 0, 0, shrink ? cv::INTER_AREA : cv::INTER_LINEAR);
  }
}

void CheckView(const BundleView& v, const char* what) {
  SKYSWEEP_REQUIRE(!v.image.empty()) << "bundle " << what << " image '" << v.name << "' is empty";
  SKYSWEEP_REQUIRE(v.image.channels() == 1 || v.image.channels() == 3 || v.image.channels() == 4)
      << "bundle " << what << " image '" << v.name << "' has " << v.image.channels()
      << " channels (expected 1 or 3)";
  SKYSWEEP_REQUIRE(v.camera.width() == v.image.width() && v.camera.height() == v.image.height())
      << "bundle " << what << " image '" << v.name << "' is " << v.image.width() << "x"
      << v.image.height() << " but its camera is " << v.camera.width() << "x"
      << v.camera.height();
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
  DepthOptions options_;
  std::array<ImageU8, 5> gray_;  // 0 = reference, 1..4 = matching 0..3
  std::array<ImageU8, 5> smooth_;  // pre-filtered gray images
  std::array<Image<std::uint64_t>, 5> census_;
  WarpTable warps_;
  ScratchArray<std::uint8_t> cost_;
  ScratchArray<std::uint16_t> sum_;
  SgmScratch sgm_;
  std::vector<std::vector<std::uint8_t>> line_masks_;  // per domain
  ImageF32 dom_index_, dom_conf_, pre_median_;

  // LSD segments (cv::LineSegmentDetector) of the reference gray image in `rect` grown by a
  // margin, rasterised into the rect's mask (row-major, rect.width() x rect.height()). Per domain,
  // so the cost scales with the RoI area.
  void LineMask(const PixelRect& rect, int w, int h, std::vector<std::uint8_t>* mask) const {
    constexpr int kMargin = 8;
    const int x0 = std::max(0, rect.x0 - kMargin), y0 = std::max(0, rect.y0 - kMargin);
    const int x1 = std::min(w, rect.x1 + kMargin), y1 = std::min(h, rect.y1 + kMargin);
    const cv::Mat gray(h, w, CV_8UC1, const_cast<std::uint8_t*>(gray_[0].data()), static_cast<std::size_t>(gray_[0].stride()));
    const cv::Mat crop = gray(cv::Rect(x0, y0, x1 - x0, y1 - y0)).clone();
    // One detector per call: calls run concurrently (one per domain task).
    cv::Ptr<cv::LineSegmentDetector> lsd = cv::createLineSegmentDetector(cv::LSD_REFINE_STD);
    std::vector<cv::Vec4f> lines;
    lsd->detect(crop, lines);
    // Segment coordinates are in the crop's pixel-index frame (centre of pixel i at i).
    cv::Mat m(rect.height(), rect.width(), CV_8UC1, mask->data());
    const cv::Point shift(x0 - rect.x0, y0 - rect.y0);
    int used = 0;
    for (const cv::Vec4f& l : lines) {
      const double len = std::hypot(l[2] - l[0], l[3] - l[1]);
      if (len < options_.lsd_min_length) continue;
      cv::line(m, cv::Point(cvRound(l[0]), cvRound(l[1])) + shift,
               cv::Point(cvRound(l[2]), cvRound(l[3])) + shift, cv::Scalar(255),
               options_.lsd_line_width, cv::LINE_8);
      ++used;
    }
    SKYSWEEP_LOG(kDebug) << "depth: LSD found " << lines.size() << " segments, " << used
                         << " used";
  }
};

DepthResult DepthEngineImpl::Run(const Bundle& bundle, const std::vector<Roi>& rois) {
  const DepthOptions& o = options_;
  const bool simd = o.use_simd;
  const int threads = ResolveNumThreads(o.num_threads);
  DepthResult result;
  Timer timer;

  // ---- preprocess: gray, processing scale, cameras.
  CheckView(bundle.reference, "reference");
  for (const BundleView& m : bundle.matching) CheckView(m, "matching");
  const int W = bundle.reference.image.width(), H = bundle.reference.image.height();
  ValidateRois(rois, W, H, "rois");
  const int w = ScaledSize(W, o.scale), h = ScaledSize(H, o.scale);
  const Camera ref_cam = bundle.reference.camera.Resized(w, h);
  std::array<Camera, 4> cams;
  ToGrayResized(bundle.reference, w, h, &gray_[0]);
  for (int v = 0; v < 4; ++v) {
    const BundleView& m = bundle.matching[v];
    const int mw = ScaledSize(m.image.width(), o.scale), mh = ScaledSize(m.image.height(), o.scale);
    cams[v] = m.camera.Resized(mw, mh);
    ToGrayResized(m, mw, mh, &gray_[v + 1]);
  }
  result.camera = ref_cam;
  result.timings.Add("preprocess", timer.ElapsedMs());

  // ---- domains: the full image or the RoI boxes at processing scale.
  // domains[i]: the SGM domain (boxes grown by roi_margin), boxes[i]: the pixels it writes.
  std::vector<PixelRect> domains;
  std::vector<std::vector<PixelRect>> boxes;
  if (rois.empty()) {
    domains.push_back(PixelRect{0, 0, w, h});
    boxes.push_back({domains.back()});
  } else {
    const double sx = static_cast<double>(w) / W, sy = static_cast<double>(h) / H;
    for (const Roi& r : rois) {
      Roi s = r;
      s.x0 *= sx;
      s.x1 *= sx;
      s.y0 *= sy;
      s.y1 *= sy;
      const PixelRect rect = s.CoveredPixels(w, h);
      if (rect.empty()) continue;
      boxes.push_back({rect});
      const int m = o.roi_margin;
      domains.push_back(PixelRect{std::max(0, rect.x0 - m), std::max(0, rect.y0 - m),
                                  std::min(w, rect.x1 + m), std::min(h, rect.y1 + m)});
    }
    MergeOverlappingDomains(&domains, &boxes);
  }

  // ---- Census of all five images (whole images, once) and the LSD masks of the domains, as
  // independent tasks (LSD is single-threaded; running it beside the Census keeps both cores busy).
  timer.Restart();
  line_masks_.resize(domains.size());
  // Tasks [0, num_lsd): LSD of each domain (the longest, scheduled first), then the 5 Census.
  const int num_lsd = static_cast<int>(o.lsd_adaptive_p2 ? domains.size() : 0);
  const int num_tasks = num_lsd + 5;
  auto task = [&](int t) {
    if (t < num_lsd) {
      const PixelRect& rect = domains[t];
      line_masks_[t].assign(static_cast<std::size_t>(rect.width()) * rect.height(), 0);
      LineMask(rect, w, h, &line_masks_[t]);
      return;
    }
    const int i = t - num_lsd;
    const ImageU8* src = &gray_[i];
    if (o.census_prefilter_sigma > 0) {
      ImageU8& sm = smooth_[i];
      if (sm.width() != gray_[i].width() || sm.height() != gray_[i].height()) {
        sm.Reset(gray_[i].width(), gray_[i].height());
      }
      const cv::Mat in_mat(gray_[i].height(), gray_[i].width(), CV_8UC1, gray_[i].data(),
                           static_cast<std::size_t>(gray_[i].stride()));
      cv::Mat out_mat(sm.height(), sm.width(), CV_8UC1, sm.data(),
                      static_cast<std::size_t>(sm.stride()));
      cv::GaussianBlur(in_mat, out_mat, cv::Size(0, 0), o.census_prefilter_sigma,
                       o.census_prefilter_sigma, cv::BORDER_REPLICATE);
      src = &sm;
    }
    if (census_[i].width() != gray_[i].width() || census_[i].height() != gray_[i].height()) {
      census_[i].Reset(gray_[i].width(), gray_[i].height());
    }
    if (simd) {
      Census(src->view(), census_[i].view(), 1);
    } else {
      CensusReference(src->view(), census_[i].view());
    }
  };
  if (!o.lsd_adaptive_p2) {
    for (auto& m : line_masks_) m.clear();
  }
  ParallelFor(0, num_tasks, 1, simd ? threads : 1, [&](int t0, int t1) {
    for (int t = t0; t < t1; ++t) task(t);
  });
  result.timings.Add("census_lsd", timer.ElapsedMs());

  // ---- planes and homographies.
  const std::vector<SweepPlane> planes = MakeSweepPlanes(ref_cam, o);
  const int D = static_cast<int>(planes.size());
  const int Dpad = (D + 15) / 16 * 16;
  warps_.num_planes = D;
  for (int v = 0; v < 4; ++v) {
    warps_.width[v] = cams[v].width();
    warps_.height[v] = cams[v].height();
    for (int k = 0; k < 9; ++k) warps_.h[v][k].resize(Dpad);
    for (int p = 0; p < Dpad; ++p) {
      const SweepPlane& pl = planes[std::min(p, D - 1)];
      const Matrix3d Hm = PlaneInducedHomography(ref_cam, cams[v], pl.normal, pl.distance);
      for (int k = 0; k < 9; ++k) warps_.h[v][k][p] = static_cast<float>(Hm(k / 3, k % 3));
    }
  }
  std::vector<std::uint8_t> refinable(D, 0);
  for (int d = 1; d + 1 < D; ++d) {
    refinable[d] = planes[d - 1].set == planes[d].set && planes[d + 1].set == planes[d].set;
  }
  std::vector<double> inv_distance(D);
  for (int d = 0; d < D; ++d) inv_distance[d] = 1.0 / planes[d].distance;

  result.plane_index.Reset(w, h);
  result.plane_index.Fill(-1.0f);
  result.confidence.Reset(w, h);
  result.confidence.Fill(-1.0f);  // -1 = no domain yet (set to 0 at the end)

  CostInput in;
  in.ref_census = census_[0].view();
  for (int v = 0; v < 4; ++v) in.census[v] = census_[v + 1].view();
  in.warps = &warps_;
  const SgmParams sgm_params{static_cast<int>(std::lround(2 * o.p1)),
                             static_cast<int>(std::lround(2 * o.p2))};
  for (const PixelRect& rect : domains) {
    const int dw = rect.width(), dh = rect.height();
    const std::size_t volume = static_cast<std::size_t>(dw) * dh * D;
    std::uint8_t* cost = cost_.Get(volume);
    std::uint16_t* sum = sum_.Get(volume);

    timer.Restart();
    if (simd) {
      CostVolume(in, rect, cost, threads);
    } else {
      CostVolumeReference(in, rect, cost);
    }
    result.timings.Add("cost", timer.ElapsedMs());

    timer.Restart();
    const std::uint8_t* mask = o.lsd_adaptive_p2 ? line_masks_[&rect - domains.data()].data()
                                                 : nullptr;
    if (simd) {
      Sgm(cost, dw, dh, D, mask, sgm_params, sum, &sgm_, threads);
    } else {
      SgmReference(cost, dw, dh, D, mask, sgm_params, sum);
    }
    result.timings.Add("sgm", timer.ElapsedMs());

    timer.Restart();
    if (dom_index_.width() != dw || dom_index_.height() != dh) {
      dom_index_.Reset(dw, dh);
      dom_conf_.Reset(dw, dh);
    }
    if (simd) {
      Wta(sum, dw, dh, D, refinable.data(), o.refine, dom_index_.view(), dom_conf_.view(),
          threads);
    } else {
      WtaReference(sum, dw, dh, D, refinable.data(), o.refine, dom_index_.view(),
                   dom_conf_.view());
    }
    // Fuse: the higher confidence wins, the earlier domain on ties.
    for (const PixelRect& box : boxes[&rect - domains.data()]) {
      for (int y = box.y0; y < box.y1; ++y) {
        for (int x = box.x0; x < box.x1; ++x) {
          float& fc = result.confidence(x, y);
          const float c = dom_conf_(x - rect.x0, y - rect.y0);
          if (c > fc) {
            fc = c;
            result.plane_index(x, y) = dom_index_(x - rect.x0, y - rect.y0);
          }
        }
      }
    }
    result.timings.Add("wta", timer.ElapsedMs());
  }

  // ---- depth by ray-plane intersection (inverse distance interpolated for fractional indices).
  timer.Restart();
  long long covered = 0;
  if (pre_median_.width() != w || pre_median_.height() != h) pre_median_.Reset(w, h);
  const double fx = ref_cam.fx(), fy = ref_cam.fy(), cx = ref_cam.cx(), cy = ref_cam.cy();
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      float& conf = result.confidence(x, y);
      float depth = 0.0f;
      if (conf >= 0.0f) {
        ++covered;
        const float index = result.plane_index(x, y);
        if (conf >= o.min_confidence && index >= 0.0f) {
          int k = static_cast<int>(std::floor(index));
          double f = index - k;
          if (k >= D - 1) {
            k = D - 1;
            f = 0;
          }
          const double invd =
              f > 0 ? inv_distance[k] + f * (inv_distance[k + 1] - inv_distance[k])
                    : inv_distance[k];
          const Eigen::Vector3d r((x + 0.5 - cx) / fx, (y + 0.5 - cy) / fy, 1.0);
          const double z = -1.0 / (invd * planes[k].normal.dot(r));
          if (std::isfinite(z) && z > 0) depth = static_cast<float>(z);
        }
      } else {
        conf = 0.0f;
      }
      pre_median_(x, y) = depth;
    }
  }
  result.roi_area_share = static_cast<double>(covered) / (static_cast<double>(w) * h);
  result.timings.Add("depth", timer.ElapsedMs());

  timer.Restart();
  result.depth.Reset(w, h);
  if (o.median) {
    if (simd) {
      Median3x3(pre_median_.view(), result.depth.view(), threads);
    } else {
      Median3x3Reference(pre_median_.view(), result.depth.view());
    }
  } else {
    for (int y = 0; y < h; ++y) std::copy_n(pre_median_.Row(y), w, result.depth.Row(y));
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
      planes.push_back(SweepPlane{n, 1.0 / (inv_near + t * (inv_far - inv_near)),
                                  static_cast<int>(s)});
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
  SKYSWEEP_REQUIRE(margin >= 0 && margin < 1) << "depth range margin " << margin
                                              << " must be in [0, 1)";
  std::vector<double> z;
  for (const Eigen::Vector3d& X : points) {
    const Eigen::Vector3d xc = camera.WorldToCamera(X);
    if (!(xc.z() > 0) || !xc.allFinite()) continue;
    const auto px = camera.Project(X);
    if (!px || !camera.InImage(*px)) continue;
    z.push_back(xc.z());
  }
  SKYSWEEP_REQUIRE(z.size() >= 8) << "only " << z.size()
                                  << " sparse points lie in front of the reference camera "
                                     "(need >= 8 to derive a depth range; give --depth-range)";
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
    case 2: return "avx512";
    case 1: return "avx2";
    default: return "scalar";
  }
}

}  // namespace skysweep::depth
