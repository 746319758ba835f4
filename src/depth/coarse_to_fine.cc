// Coarse-to-fine plane sweep: coarse plane sets, coarse rects and masks, band offsets
// (coarse_to_fine.h).
#include "coarse_to_fine.h"

#include <algorithm>
#include <cmath>

#include "skysweep/core/error.h"

namespace skysweep::depth {

std::vector<PlaneSet> CoarsePlaneSets(const std::vector<PlaneSet>& fine) {
  std::vector<PlaneSet> coarse = fine;
  for (PlaneSet& s : coarse) s.num_planes = std::max(2, s.num_planes / 2);
  return coarse;
}

std::vector<PlaneSet> PlaneSetsAtImageStep(const std::vector<PlaneSet>& sets,
                                           const DepthRange& image, const DepthRange& range,
                                           int min_planes, int multiple, DepthRange* snapped) {
  *snapped = range;
  const int n = sets.front().num_planes;
  if (n < 2) return sets;
  // Set 0's image plane i has inverse depth u(i) = u_near - i * step.
  const double u_near = 1.0 / image.min_depth;
  const double step = (u_near - 1.0 / image.max_depth) / (n - 1);
  const double position_near = (u_near - 1.0 / range.min_depth) / step;
  const double position_far = (u_near - 1.0 / range.max_depth) / step;
  if (!(position_far - position_near + 1 < n)) return sets;
  long long i0 = static_cast<long long>(std::floor(position_near + 1e-9));
  long long i1 = static_cast<long long>(std::ceil(position_far - 1e-9));
  const long long span_planes = i1 - i0 + 1;
  const long long want = std::max<long long>(std::min(min_planes, n),
                                             (span_planes + multiple - 1) / multiple * multiple);
  if (span_planes < want) {
    const long long grow = want - span_planes;
    i0 -= grow / 2;
    i1 += grow - grow / 2;
  }
  // Fewer planes than the sets have, and the far end in front of the camera (u > 0).
  if (!(i1 - i0 + 1 < n) || !(u_near - static_cast<double>(i1) * step > 0)) return sets;
  snapped->min_depth = 1.0 / (u_near - static_cast<double>(i0) * step);
  snapped->max_depth = 1.0 / (u_near - static_cast<double>(i1) * step);
  std::vector<PlaneSet> out = sets;
  const long long span = i1 - i0;
  out.front().num_planes = static_cast<int>(span + 1);
  for (std::size_t s = 1; s < out.size(); ++s) {
    const double scaled = static_cast<double>(span) * (sets[s].num_planes - 1) / (n - 1);
    const int count = std::max(2, static_cast<int>(std::lround(scaled)) + 1);
    out[s].num_planes = std::min(sets[s].num_planes, (count + multiple - 1) / multiple * multiple);
  }
  return out;
}

PixelRect CoarseRect(const PixelRect& rect, int coarse_width, int coarse_height) {
  return PixelRect{std::min(rect.x0 / 2, coarse_width), std::min(rect.y0 / 2, coarse_height),
                   std::min(CoarseSize(rect.x1), coarse_width),
                   std::min(CoarseSize(rect.y1), coarse_height)};
}

PixelRect FineRect(const PixelRect& coarse_rect, int width, int height) {
  return PixelRect{std::min(2 * coarse_rect.x0, width), std::min(2 * coarse_rect.y0, height),
                   std::min(2 * coarse_rect.x1, width), std::min(2 * coarse_rect.y1, height)};
}

namespace {
// [lo, hi) grown around its centre to at least `size` (when the limit allows), inside [0, limit).
void GrowToSize(int size, int limit, int* lo, int* hi) {
  if (*hi - *lo >= size) return;
  if (size >= limit) {
    *lo = 0;
    *hi = limit;
    return;
  }
  const int start = std::clamp((*lo + *hi - size) / 2, 0, limit - size);
  *lo = start;
  *hi = start + size;
}
}  // namespace

std::vector<CoarseDomain> PlanCoarseDomains(const std::vector<PixelRect>& domain_rects, int width,
                                            int height, int min_size) {
  const int cw = CoarseSize(width), ch = CoarseSize(height);
  std::vector<CoarseDomain> passes;
  for (std::size_t i = 0; i < domain_rects.size(); ++i) {
    PixelRect c = CoarseRect(domain_rects[i], cw, ch);
    GrowToSize(min_size, cw, &c.x0, &c.x1);
    GrowToSize(min_size, ch, &c.y0, &c.y1);
    passes.push_back(CoarseDomain{c, {static_cast<int>(i)}});
  }
  for (bool merged = true; merged;) {
    merged = false;
    for (std::size_t i = 0; i < passes.size() && !merged; ++i) {
      for (std::size_t j = i + 1; j < passes.size() && !merged; ++j) {
        const PixelRect& a = passes[i].rect;
        const PixelRect& b = passes[j].rect;
        const PixelRect overlap{std::max(a.x0, b.x0), std::max(a.y0, b.y0), std::min(a.x1, b.x1),
                                std::min(a.y1, b.y1)};
        const PixelRect bound{std::min(a.x0, b.x0), std::min(a.y0, b.y0), std::max(a.x1, b.x1),
                              std::max(a.y1, b.y1)};
        if (overlap.empty() || bound.area() > a.area() + b.area()) continue;
        passes[i].rect = bound;
        passes[i].domains.insert(passes[i].domains.end(), passes[j].domains.begin(),
                                 passes[j].domains.end());
        passes.erase(passes.begin() + j);
        merged = true;
      }
    }
  }
  long long matched = 0;
  for (CoarseDomain& p : passes) {
    std::sort(p.domains.begin(), p.domains.end());
    matched += p.rect.area();
  }
  if (passes.size() > 1 && matched >= static_cast<long long>(cw) * ch) {
    std::vector<int> all(domain_rects.size());
    for (std::size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
    return {CoarseDomain{PixelRect{0, 0, cw, ch}, all}};
  }
  return passes;
}

void CoarseLineMask(const std::vector<std::uint8_t>& mask, const PixelRect& rect,
                    const PixelRect& coarse_rect, std::vector<std::uint8_t>* out) {
  const int cw = coarse_rect.width(), ch = coarse_rect.height();
  out->assign(static_cast<std::size_t>(cw) * ch, 0);
  // The part of `rect` that the coarse rect's pixels cover.
  const int x0 = std::max(rect.x0, 2 * coarse_rect.x0), x1 = std::min(rect.x1, 2 * coarse_rect.x1);
  const int y0 = std::max(rect.y0, 2 * coarse_rect.y0), y1 = std::min(rect.y1, 2 * coarse_rect.y1);
  for (int y = y0; y < y1; ++y) {
    const std::uint8_t* row = mask.data() + static_cast<std::size_t>(y - rect.y0) * rect.width();
    std::uint8_t* crow = out->data() + static_cast<std::size_t>(y / 2 - coarse_rect.y0) * cw;
    for (int x = x0; x < x1; ++x) {
      std::uint8_t& c = crow[x / 2 - coarse_rect.x0];
      c = std::max(c, row[x - rect.x0]);
    }
  }
}

CoarseToFineIndex::CoarseToFineIndex(const std::vector<PlaneSet>& fine)
    : CoarseToFineIndex(fine, DepthRange{1, 2}, DepthRange{1, 2}) {}

CoarseToFineIndex::CoarseToFineIndex(const std::vector<PlaneSet>& fine,
                                     const DepthRange& coarse_range, const DepthRange& fine_range)
    : CoarseToFineIndex(CoarsePlaneSets(fine), coarse_range, fine, fine_range) {}

CoarseToFineIndex::CoarseToFineIndex(const std::vector<PlaneSet>& coarse,
                                     const DepthRange& coarse_range,
                                     const std::vector<PlaneSet>& fine,
                                     const DepthRange& fine_range) {
  SKYSWEEP_CHECK(coarse.size() == fine.size()) << coarse.size() << " vs " << fine.size();
  // Inverse depth runs from 1 / min_depth (index 0) to 1 / max_depth (the last index) in both.
  const double c_near = 1.0 / coarse_range.min_depth, c_far = 1.0 / coarse_range.max_depth;
  const double f_near = 1.0 / fine_range.min_depth, f_far = 1.0 / fine_range.max_depth;
  const bool same = coarse_range.min_depth == fine_range.min_depth &&
                    coarse_range.max_depth == fine_range.max_depth;
  int cs = 0, fs = 0;
  for (std::size_t s = 0; s < fine.size(); ++s) {
    coarse_start_.push_back(cs);
    fine_start_.push_back(fs);
    coarse_count_.push_back(coarse[s].num_planes);
    fine_count_.push_back(fine[s].num_planes);
    const double steps = static_cast<double>(fine[s].num_planes - 1) / (coarse[s].num_planes - 1);
    if (same) {  // exactly the single-range formula
      scale_.push_back(static_cast<float>(fine[s].num_planes - 1) /
                       static_cast<float>(coarse[s].num_planes - 1));
      offset_.push_back(0.0f);
    } else {
      scale_.push_back(static_cast<float>((c_far - c_near) / (f_far - f_near) * steps));
      offset_.push_back(
          static_cast<float>((c_near - f_near) / (f_far - f_near) * (fine[s].num_planes - 1)));
    }
    cs += coarse[s].num_planes;
    fs += fine[s].num_planes;
  }
}

float CoarseToFineIndex::operator()(float coarse_index) const {
  std::size_t s = 0;
  while (s + 1 < coarse_start_.size() && coarse_index >= coarse_start_[s + 1] - 0.5f) ++s;
  const float local = coarse_index - static_cast<float>(coarse_start_[s]);
  const float fine = local * scale_[s] + offset_[s];
  return static_cast<float>(fine_start_[s]) +
         std::clamp(fine, 0.0f, static_cast<float>(fine_count_[s] - 1));
}

namespace {
int RoundUpTo16(int n) { return (n + 15) / 16 * 16; }
// std::ceil / std::lround of a float without the library calls (the baseline build has no
// SSE4.1 rounding); exact, as double holds v + 0.5 exactly.
int Ceil(float v) {
  const int i = static_cast<int>(v);
  return i + (static_cast<float>(i) < v);
}
int RoundHalfAway(float v) {
  const double d = v;
  return d >= 0 ? static_cast<int>(d + 0.5) : -static_cast<int>(-d + 0.5);
}
}  // namespace

void MakePlaneBands(ImageView<const float> coarse_index, ImageView<const float> coarse_confidence,
                    const PixelRect& coarse_rect, const PixelRect& rect,
                    const CoarseToFineIndex& to_fine, const BandLimits& limits, int num_planes,
                    PlaneBands* bands) {
  SKYSWEEP_CHECK(coarse_index.width == coarse_rect.width() &&
                 coarse_index.height == coarse_rect.height() &&
                 coarse_confidence.width == coarse_index.width &&
                 coarse_confidence.height == coarse_index.height)
      << "plane bands: coarse map sizes";
  const int cw = coarse_rect.width(), ch = coarse_rect.height();
  const std::size_t cells = static_cast<std::size_t>(cw) * ch;
  // The fine-index winner of every coarse cell, and its 3x3 minimum and maximum (borders
  // clamped), separably: first along each row, then across rows.
  std::vector<float> fine(cells), row_lo(cells), row_hi(cells);
  for (int y = 0; y < ch; ++y) {
    float* f = fine.data() + static_cast<std::size_t>(y) * cw;
    for (int x = 0; x < cw; ++x) f[x] = to_fine(coarse_index(x, y));
    float* lo = row_lo.data() + static_cast<std::size_t>(y) * cw;
    float* hi = row_hi.data() + static_cast<std::size_t>(y) * cw;
    for (int x = 0; x < cw; ++x) {
      const float a = f[x > 0 ? x - 1 : 0], b = f[x], c = f[x + 1 < cw ? x + 1 : cw - 1];
      lo[x] = std::min(a, std::min(b, c));
      hi[x] = std::max(a, std::max(b, c));
    }
  }
  const int max_planes = std::min(limits.max_planes, num_planes);
  const int min_planes = std::min(limits.min_planes, max_planes);
  const int ambiguous_planes = std::clamp(limits.ambiguous_planes, min_planes, max_planes);
  std::vector<std::uint16_t> cell_first(cells), cell_count(cells);
  for (int y = 0; y < ch; ++y) {
    const std::size_t r = static_cast<std::size_t>(y) * cw;
    const std::size_t up = static_cast<std::size_t>(y > 0 ? y - 1 : 0) * cw;
    const std::size_t down = static_cast<std::size_t>(y + 1 < ch ? y + 1 : ch - 1) * cw;
    for (int x = 0; x < cw; ++x) {
      const float own = fine[r + x];
      const float lo = std::min(row_lo[up + x], std::min(row_lo[r + x], row_lo[down + x]));
      const float hi = std::max(row_hi[up + x], std::max(row_hi[r + x], row_hi[down + x]));
      const int span = Ceil(hi) - static_cast<int>(lo) + 1 + 2 * limits.margin;  // lo >= 0
      int count = RoundUpTo16(std::max(span, min_planes));
      float centre = 0.5f * (lo + hi);
      if (coarse_confidence(x, y) < limits.ambiguous_confidence)
        count = std::max(count, ambiguous_planes);
      if (count > max_planes) {
        count = max_planes;
        if (span > max_planes) centre = own;
      }
      count = std::min(count, num_planes);
      const int first = RoundHalfAway(centre - 0.5f * static_cast<float>(count - 1));
      cell_first[r + x] = static_cast<std::uint16_t>(std::clamp(first, 0, num_planes - count));
      cell_count[r + x] = static_cast<std::uint16_t>(count);
    }
  }
  // Every pixel takes the band of its coarse cell (x / 2, y / 2, clamped into the coarse rect).
  const int w = rect.width();
  const std::size_t n = static_cast<std::size_t>(w) * rect.height();
  bands->first.resize(n);
  bands->count.resize(n);
  std::vector<int> cell_of_column(w);
  for (int x = rect.x0; x < rect.x1; ++x)
    cell_of_column[x - rect.x0] = std::clamp(x / 2 - coarse_rect.x0, 0, cw - 1);
  for (int y = rect.y0; y < rect.y1; ++y) {
    const std::size_t cell_row =
        static_cast<std::size_t>(std::clamp(y / 2 - coarse_rect.y0, 0, ch - 1)) * cw;
    const std::uint16_t* cf = cell_first.data() + cell_row;
    const std::uint16_t* cc = cell_count.data() + cell_row;
    std::uint16_t* first = bands->first.data() + static_cast<std::size_t>(y - rect.y0) * w;
    std::uint16_t* count = bands->count.data() + static_cast<std::size_t>(y - rect.y0) * w;
    for (int i = 0; i < w; ++i) {
      first[i] = cf[cell_of_column[i]];
      count[i] = cc[cell_of_column[i]];
    }
  }
  bands->Pack();
}

}  // namespace skysweep::depth
