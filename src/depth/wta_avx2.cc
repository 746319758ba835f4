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
  const auto choose = [](const std::uint16_t* s, int D) {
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
      // The minimum outside [first - 1, last + 1]: lanes inside it are masked to 0xFFFF by an
      // unsigned range compare of their plane index (d - lo <= hi - lo).
      const __m256i lanes = _mm256_setr_epi16(0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15);
      const __m256i bias = _mm256_set1_epi16(static_cast<short>(0x8000));
      const __m256i span = _mm256_set1_epi16(static_cast<short>((last - first + 2) ^ 0x8000));
      __m256i m2 = _mm256_set1_epi16(-1);
      for (int k = 0; k < D; k += 16) {
        const __m256i d =
            _mm256_add_epi16(lanes, _mm256_set1_epi16(static_cast<short>(k - first + 1)));
        // d - (first - 1) > last - first + 2 (unsigned, via the sign bias): outside the plateau.
        const __m256i outside = _mm256_cmpgt_epi16(_mm256_xor_si256(d, bias), span);
        const __m256i v = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(s + k));
        m2 = _mm256_min_epu16(
            m2, _mm256_or_si256(v, _mm256_andnot_si256(outside, _mm256_set1_epi16(-1))));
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
