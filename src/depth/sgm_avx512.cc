// AVX-512 (BW) SGM kernel: the AVX2 kernel (sgm_avx2.cc) with 32 planes per vector; requires
// num_planes % 32 == 0. Bit-identical to SgmReference.
// GCC 12 false positive inside avx512fintrin.h (_mm512_undefined_* behind the casts).
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

#include <cstddef>
#include <cstdint>
#include <utility>

#include "depth/simd_target.h"
#include "depth/stages.h"

// Everything below is compiled for AVX-512 only (simd_target.h); the headers above stay baseline.
SKYSWEEP_TARGET_AVX512_BEGIN
#include "depth/sgm_group_rows.h"

namespace skysweep::depth {
namespace {
// Each pixel slot holds [16 pad][num_planes][16 pad] uint16; pads are 0xFFFF so the d-1 / d+1
// unaligned loads at the ends see "infinite" neighbours.
constexpr int kPad = 16;
inline int SlotSize(int num_planes) { return num_planes + 2 * kPad; }

inline std::uint16_t HorizontalMin(__m512i v512) {
  const __m256i v =
      _mm256_min_epu16(_mm512_castsi512_si256(v512), _mm512_extracti64x4_epi64(v512, 1));
  const __m128i m = _mm_min_epu16(_mm256_castsi256_si128(v), _mm256_extracti128_si256(v, 1));
  return static_cast<std::uint16_t>(_mm_cvtsi128_si32(_mm_minpos_epu16(m)) & 0xFFFF);
}
}  // namespace

void SgmGroupAvx512(const std::uint8_t* cost, int width, int height, int num_planes,
                    const std::uint8_t* line_mask, const SgmParams& params, int sign, int row_begin,
                    int row_end, bool accumulate, std::uint16_t* sum, std::uint16_t* buffer) {
  const int D = num_planes, Ds = SlotSize(D), w = width, S = sign;
  internal::SgmGroupRows rows(buffer, w, Ds);
  std::uint16_t* const zero = rows.zero;
  std::uint16_t* const hmin = rows.hmin;
  if (row_begin == 0) {
    // Pads of every slot = 0xFFFF, the zero slot's planes = 0.
    for (std::size_t s = 0; s < static_cast<std::size_t>(7 * w + 1); ++s) {
      std::uint16_t* slot = buffer + s * Ds;
      for (int i = 0; i < kPad; ++i) slot[i] = slot[kPad + D + i] = 0xFFFF;
    }
    for (int d = 0; d < D; ++d) zero[kPad + d] = 0;
  }
  // The previous / current row buffers alternate every row: after an odd number of rows the
  // previous row of the sweep is in cur[].
  if (row_begin % 2 != 0) rows.NextRow();
  const __m512i p1v = _mm512_set1_epi16(static_cast<short>(params.p1_half_bits));

  for (int yi = row_begin; yi < row_end; ++yi) {
    const int y = S > 0 ? yi : height - 1 - yi;
    const bool has_row = yi > 0;
    for (int xi = 0; xi < w; ++xi) {
      const int x = S > 0 ? xi : w - 1 - xi;
      const std::size_t i = static_cast<std::size_t>(y) * w + x;
      const std::uint8_t* c = cost + i * D;
      const int p2 =
          (line_mask != nullptr && line_mask[i] != 0) ? params.p1_half_bits : params.p2_half_bits;
      // Predecessors of the 4 paths: (x - S, y), (x - S, y - S), (x, y - S), (x + S, y - S).
      const internal::SgmGroupRows::Predecessors q = rows.At(x, S, w, has_row, Ds, kPad);
      const std::uint16_t* const* pr = q.slot;
      const std::uint16_t* pm = q.min;
      std::uint16_t* const* out = q.out;
      __m512i mins[4], mp[4], mp2[4];
      for (int j = 0; j < 4; ++j) {
        mins[j] = _mm512_set1_epi16(-1);
        mp[j] = _mm512_set1_epi16(static_cast<short>(pm[j]));
        mp2[j] = _mm512_set1_epi16(static_cast<short>(pm[j] + p2));
      }
      std::uint16_t* s = sum + i * D;
      for (int k = 0; k < D; k += 32) {
        const __m512i cv =
            _mm512_cvtepu8_epi16(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(c + k)));
        __m512i acc = accumulate ? _mm512_loadu_si512(s + k) : _mm512_setzero_si512();
        for (int j = 0; j < 4; ++j) {
          const std::uint16_t* p = pr[j] + k;
          const __m512i a = _mm512_loadu_si512(p);
          const __m512i am = _mm512_loadu_si512(p - 1);
          const __m512i ap = _mm512_loadu_si512(p + 1);
          __m512i t = _mm512_min_epu16(_mm512_adds_epu16(am, p1v), _mm512_adds_epu16(ap, p1v));
          t = _mm512_min_epu16(t, a);
          t = _mm512_min_epu16(t, mp2[j]);
          const __m512i l = _mm512_sub_epi16(_mm512_add_epi16(cv, t), mp[j]);
          _mm512_storeu_si512(out[j] + k, l);
          mins[j] = _mm512_min_epu16(mins[j], l);
          acc = _mm512_add_epi16(acc, l);
        }
        _mm512_storeu_si512(s + k, acc);
      }
      hmin[x] = HorizontalMin(mins[0]);
      for (int j = 0; j < 3; ++j) rows.mcur[j][x] = HorizontalMin(mins[j + 1]);
    }
    rows.NextRow();
  }
}

}  // namespace skysweep::depth

SKYSWEEP_TARGET_END
