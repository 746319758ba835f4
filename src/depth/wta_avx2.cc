// AVX2 winner-take-all (optionally over per-pixel bands): vector minimum + phminposuw for S1 and
// the first arg-min, a masked copy for the second-best cost; the float tail is shared with the
// reference (wta_kernel.h).

#include <cstdint>

#include "simd_target.h"
#include "stages.h"

// Everything below is compiled for AVX2 only (simd_target.h); the headers above stay baseline.
SKYSWEEP_TARGET_AVX2_BEGIN
#include "wta_kernel.h"

namespace skysweep::depth {
namespace {
inline unsigned HorizontalMin(__m256i v) {
  const __m128i m = _mm_min_epu16(_mm256_castsi256_si128(v), _mm256_extracti128_si256(v, 1));
  return static_cast<unsigned>(_mm_cvtsi128_si32(_mm_minpos_epu16(m)) & 0xFFFF);
}
}  // namespace

void WtaRowsAvx2(const std::uint16_t* sum, const PlaneBands* bands, int width, int num_planes,
                 const std::uint8_t* refinable, bool refine, ImageView<float> plane_index,
                 ImageView<float> confidence, int y0, int y1) {
  alignas(32) std::uint16_t tmp[1024];
  const auto choose = [&tmp](const std::uint16_t* s, int D) {
    __m256i m = _mm256_set1_epi16(-1);
    for (int k = 0; k < D; k += 16) {
      m = _mm256_min_epu16(m, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(s + k)));
    }
    const unsigned s1 = HorizontalMin(m);
    const __m256i s1v = _mm256_set1_epi16(static_cast<short>(s1));
    int first = 0;
    for (int k = 0; k < D; k += 16) {
      const __m256i eq =
          _mm256_cmpeq_epi16(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(s + k)), s1v);
      const unsigned mask = static_cast<unsigned>(_mm256_movemask_epi8(eq));
      if (mask != 0) {
        first = k + __builtin_ctz(mask) / 2;
        break;
      }
    }
    int last = first;
    while (last + 1 < D && s[last + 1] == s1) ++last;
    const int best = first + (last - first) / 2;
    unsigned s2;
    if (first - 1 > 0 || last + 1 < D - 1) {
      for (int k = 0; k < D; k += 16) {
        _mm256_store_si256(reinterpret_cast<__m256i*>(tmp + k),
                           _mm256_loadu_si256(reinterpret_cast<const __m256i*>(s + k)));
      }
      for (int d = first - 1; d <= last + 1; ++d) {
        if (d >= 0 && d < D) tmp[d] = 0xFFFF;
      }
      __m256i m2 = _mm256_set1_epi16(-1);
      for (int k = 0; k < D; k += 16) {
        m2 = _mm256_min_epu16(m2, _mm256_load_si256(reinterpret_cast<const __m256i*>(tmp + k)));
      }
      s2 = HorizontalMin(m2);
    } else {
      s2 = s1;
    }
    return internal::WtaChoice{best, s1, s2};
  };
  internal::WtaRowsWith(sum, bands, width, num_planes, refinable, refine, plane_index, confidence,
                        y0, y1, choose);
}

}  // namespace skysweep::depth

SKYSWEEP_TARGET_END
