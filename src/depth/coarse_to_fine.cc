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

PixelRect CoarseRect(const PixelRect& rect, int coarse_width, int coarse_height) {
  return PixelRect{std::min(rect.x0 / 2, coarse_width), std::min(rect.y0 / 2, coarse_height),
                   std::min(CoarseSize(rect.x1), coarse_width),
                   std::min(CoarseSize(rect.y1), coarse_height)};
}

void CoarseLineMask(const std::vector<std::uint8_t>& mask, const PixelRect& rect,
                    const PixelRect& coarse_rect, std::vector<std::uint8_t>* out) {
  const int cw = coarse_rect.width(), ch = coarse_rect.height();
  out->assign(static_cast<std::size_t>(cw) * ch, 0);
  for (int y = rect.y0; y < rect.y1; ++y) {
    const std::uint8_t* row = mask.data() + static_cast<std::size_t>(y - rect.y0) * rect.width();
    std::uint8_t* crow = out->data() + static_cast<std::size_t>(y / 2 - coarse_rect.y0) * cw;
    for (int x = rect.x0; x < rect.x1; ++x) {
      std::uint8_t& c = crow[x / 2 - coarse_rect.x0];
      c = std::max(c, row[x - rect.x0]);
    }
  }
}

CoarseToFineIndex::CoarseToFineIndex(const std::vector<PlaneSet>& fine) {
  const std::vector<PlaneSet> coarse = CoarsePlaneSets(fine);
  int cs = 0, fs = 0;
  for (std::size_t s = 0; s < fine.size(); ++s) {
    coarse_start_.push_back(cs);
    fine_start_.push_back(fs);
    coarse_count_.push_back(coarse[s].num_planes);
    fine_count_.push_back(fine[s].num_planes);
    cs += coarse[s].num_planes;
    fs += fine[s].num_planes;
  }
}

float CoarseToFineIndex::operator()(float coarse_index) const {
  std::size_t s = 0;
  while (s + 1 < coarse_start_.size() && coarse_index >= coarse_start_[s + 1] - 0.5f) ++s;
  const float local = coarse_index - static_cast<float>(coarse_start_[s]);
  const float scale =
      static_cast<float>(fine_count_[s] - 1) / static_cast<float>(coarse_count_[s] - 1);
  const float fine = local * scale;
  return static_cast<float>(fine_start_[s]) +
         std::clamp(fine, 0.0f, static_cast<float>(fine_count_[s] - 1));
}

namespace {
int RoundUpTo16(int n) { return (n + 15) / 16 * 16; }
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
  // The fine-index winner of every coarse cell, then per cell its band (3x3 rule).
  std::vector<float> fine(static_cast<std::size_t>(cw) * ch);
  for (int y = 0; y < ch; ++y)
    for (int x = 0; x < cw; ++x)
      fine[static_cast<std::size_t>(y) * cw + x] = to_fine(coarse_index(x, y));
  const int max_planes = std::min(limits.max_planes, num_planes);
  const int min_planes = std::min(limits.min_planes, max_planes);
  std::vector<std::uint16_t> cell_first(fine.size()), cell_count(fine.size());
  for (int y = 0; y < ch; ++y) {
    for (int x = 0; x < cw; ++x) {
      const float own = fine[static_cast<std::size_t>(y) * cw + x];
      float lo = own, hi = own;
      for (int dy = -1; dy <= 1; ++dy) {
        const int yy = std::clamp(y + dy, 0, ch - 1);
        for (int dx = -1; dx <= 1; ++dx) {
          const float v = fine[static_cast<std::size_t>(yy) * cw + std::clamp(x + dx, 0, cw - 1)];
          lo = std::min(lo, v);
          hi = std::max(hi, v);
        }
      }
      const int span = static_cast<int>(std::ceil(hi)) - static_cast<int>(std::floor(lo)) + 1 +
                       2 * limits.margin;
      int count = RoundUpTo16(std::max(span, min_planes));
      float centre = 0.5f * (lo + hi);
      if (coarse_confidence(x, y) < limits.ambiguous_confidence) count = max_planes;
      if (count > max_planes) {
        count = max_planes;
        if (span > max_planes) centre = own;
      }
      count = std::min(count, num_planes);
      const int first =
          static_cast<int>(std::lround(centre - 0.5f * static_cast<float>(count - 1)));
      cell_first[static_cast<std::size_t>(y) * cw + x] =
          static_cast<std::uint16_t>(std::clamp(first, 0, num_planes - count));
      cell_count[static_cast<std::size_t>(y) * cw + x] = static_cast<std::uint16_t>(count);
    }
  }
  const std::size_t n = static_cast<std::size_t>(rect.width()) * rect.height();
  bands->first.resize(n);
  bands->count.resize(n);
  for (int y = rect.y0; y < rect.y1; ++y) {
    const int cy = std::clamp(y / 2 - coarse_rect.y0, 0, ch - 1);
    const std::size_t row = static_cast<std::size_t>(y - rect.y0) * rect.width();
    for (int x = rect.x0; x < rect.x1; ++x) {
      const std::size_t cell =
          static_cast<std::size_t>(cy) * cw + std::clamp(x / 2 - coarse_rect.x0, 0, cw - 1);
      bands->first[row + x - rect.x0] = cell_first[cell];
      bands->count[row + x - rect.x0] = cell_count[cell];
    }
  }
  bands->Pack();
}

}  // namespace skysweep::depth
