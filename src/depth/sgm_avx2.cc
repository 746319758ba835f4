// AVX2 SGM kernel: one group of four paths (forward: from left, top-left, top, top-right; or the
// mirrored backward group) over a range of rows of its sweep, 16 planes per vector, uint16 path
// costs with saturated neighbour terms, stored into or added to the sums. Bit-identical to
// SgmReference (exact integer arithmetic, no saturation occurs for valid penalties).

#include <cstddef>
#include <cstdint>
#include <utility>

#include "depth/simd_target.h"
#include "depth/stages.h"

// Everything below is compiled for AVX2 only (simd_target.h); the headers above stay baseline.
SKYSWEEP_TARGET_AVX2_BEGIN
#include "depth/sgm_avx2_step.h"
#include "depth/sgm_group_rows.h"

namespace skysweep::depth {
namespace {
// Each pixel slot holds [16 pad][num_planes][16 pad] uint16; pads are 0xFFFF so the d-1 / d+1
// unaligned loads at the ends see "infinite" neighbours.
constexpr int kPad = 16;
inline int SlotSize(int num_planes) { return num_planes + 2 * kPad; }

}  // namespace

std::size_t SgmGroupBufferElements(int width, int num_planes) {
  return internal::SgmGroupRows::Elements(width, SlotSize(num_planes));
}

void SgmGroupAvx2(const std::uint8_t* cost, int width, int height, int num_planes,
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
  const __m256i p1v = _mm256_set1_epi16(static_cast<short>(params.p1_half_bits));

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
      __m256i mins[4], mp[4], mp2[4];
      for (int j = 0; j < 4; ++j) {
        mins[j] = _mm256_set1_epi16(-1);
        mp[j] = _mm256_set1_epi16(static_cast<short>(pm[j]));
        mp2[j] = _mm256_set1_epi16(static_cast<short>(pm[j] + p2));
      }
      std::uint16_t* s = sum + i * D;
      for (int k = 0; k < D; k += 16) {
        const __m256i cv =
            _mm256_cvtepu8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(c + k)));
        __m256i acc = accumulate ? _mm256_loadu_si256(reinterpret_cast<const __m256i*>(s + k))
                                 : _mm256_setzero_si256();
        for (int j = 0; j < 4; ++j) {
          const __m256i l = internal::PathStep16(pr[j] + k, cv, p1v, mp[j], mp2[j]);
          _mm256_storeu_si256(reinterpret_cast<__m256i*>(out[j] + k), l);
          mins[j] = _mm256_min_epu16(mins[j], l);
          acc = _mm256_add_epi16(acc, l);
        }
        _mm256_storeu_si256(reinterpret_cast<__m256i*>(s + k), acc);
      }
      hmin[x] = internal::HorizontalMin16(mins[0]);
      for (int j = 0; j < 3; ++j) rows.mcur[j][x] = internal::HorizontalMin16(mins[j + 1]);
    }
    rows.NextRow();
  }
}

}  // namespace skysweep::depth

SKYSWEEP_TARGET_END
