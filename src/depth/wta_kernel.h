// Shared scalar tail of the winner-take-all stage (refinement + confidence), so the reference and
// the SIMD kernel compute the same floats. Internal linkage (included by baseline and AVX2 files).
#pragma once

#include <cstdint>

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

}  // namespace skysweep::depth::internal
