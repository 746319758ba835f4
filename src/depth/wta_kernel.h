// Shared row loop and scalar tail of the winner-take-all stage (refinement + confidence), so the
// reference and the SIMD kernel compute the same floats. Internal linkage, the template's
// instantiations included (included by baseline and AVX2 files).
#pragma once

#include <cstddef>
#include <cstdint>

#include "stages.h"

namespace skysweep::depth::internal {

// s: the pixel's D sums; best, s1 = s[best], s2 = second-best cost (|d - best| >= 2).
static inline void WtaFinish(const std::uint16_t* s, int D, int best, unsigned s1, unsigned s2,
                             const std::uint8_t* refinable, bool refine, float* index,
                             float* confidence) {
  float delta = 0.0f;
  if (refine && refinable[best] != 0 && best > 0 && best + 1 < D) {
    const int a = s[best - 1], b = s[best], c = s[best + 1];
    const int den = a - 2 * b + c;
    if (den != 0) {
      delta = static_cast<float>(a - c) / static_cast<float>(2 * den);
      delta = delta < -0.5f ? -0.5f : (delta > 0.5f ? 0.5f : delta);
    }
  }
  *index = static_cast<float>(best) + delta;
  *confidence = s2 == 0 ? 0.0f : static_cast<float>(s2 - s1) / static_cast<float>(s2);
}

// The plane a pixel's sums pick (the plateau rule of stages.h): best, s1 = s[best] and the
// second-best cost s2 (s1 where every other plane is next to the minimum run).
struct WtaChoice {
  int best;
  unsigned s1, s2;
};

// Rows [y0, y1) of num_planes planes, or (bands != nullptr) of per-pixel bands (WtaBand), the
// index and `refinable` shifted by the band's first plane: per pixel choose(s, D) -> WtaChoice
// over its D sums s, then WtaFinish.
template <typename Choose>
static inline void WtaRowsWith(const std::uint16_t* sum, const PlaneBands* bands, int width,
                               int num_planes, const std::uint8_t* refinable, bool refine,
                               ImageView<float> plane_index, ImageView<float> confidence, int y0,
                               int y1, const Choose& choose) {
  for (int y = y0; y < y1; ++y) {
    for (int x = 0; x < width; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * width + x;
      const int D = bands != nullptr ? bands->count[i] : num_planes;
      const int o = bands != nullptr ? bands->first[i] : 0;
      const std::uint16_t* s = sum + (bands != nullptr ? bands->start[i] : i * D);
      const WtaChoice c = choose(s, D);
      WtaFinish(s, D, c.best, c.s1, c.s2, refinable + o, refine, &plane_index(x, y),
                &confidence(x, y));
      plane_index(x, y) += static_cast<float>(o);
    }
  }
}

}  // namespace skysweep::depth::internal
