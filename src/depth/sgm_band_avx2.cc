// AVX2 band-limited SGM kernel (stages.h, SgmBand): one group of four paths over a range of rows
// of its sweep, as SgmGroupAvx2, with per-pixel plane bands of up to M = bands.max_count planes.
// Each pixel slot holds [pad][M][pad] uint16 with pads of M + 16 elements; everything outside the
// slot's band (pads, and the rest of the M after a shorter band) is 0xFFFF, so the predecessor's
// path costs at the current band's absolute planes are one unaligned load at the band shift
// (clamped to +-(M + 1), beyond which every loaded element is 0xFFFF): planes outside the
// predecessor's band read as infinite. Bit-identical to SgmBandReference.

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <utility>

#include "simd_target.h"
#include "stages.h"

// Everything below is compiled for AVX2 only (simd_target.h); the headers above stay baseline.
SKYSWEEP_TARGET_AVX2_BEGIN
#include "sgm_avx2_step.h"
#include "sgm_group_rows.h"

namespace skysweep::depth {
namespace {
inline int BandPad(int band) { return band + 16; }
inline int BandSlotSize(int band) { return band + 2 * BandPad(band); }

inline int ClampShift(int shift, int band) {
  return shift < -(band + 1) ? -(band + 1) : (shift > band + 1 ? band + 1 : shift);
}

// At a sweep's first row: every slot from buffer to hmin 0xFFFF (infinite) except the zero
// slot's M planes (0), and the 7 rows of band sizes 0.
inline void ResetBandGroupBuffer(std::uint16_t* buffer, std::uint16_t* hmin, std::uint16_t* zero,
                                 std::uint16_t* sizes, int M, int pad, int width) {
  std::fill(buffer, hmin, std::uint16_t{0xFFFF});
  std::fill(zero + pad, zero + pad + M, std::uint16_t{0});
  std::fill(sizes, sizes + 7 * width, std::uint16_t{0});
}
}  // namespace

std::size_t SgmBandGroupBufferElements(int width, int max_band) {
  // The group's rows (sgm_group_rows.h) + 7 rows of the slots' band sizes.
  return internal::SgmGroupRows::Elements(width, BandSlotSize(max_band)) + 7 * width;
}

void SgmBandGroupAvx2(const std::uint8_t* cost, const PlaneBands& bands, int width, int height,
                      const std::uint8_t* line_mask, const SgmParams& params, int sign,
                      int row_begin, int row_end, bool accumulate, std::uint16_t* sum,
                      std::uint16_t* buffer) {
  const int M = bands.max_count, pad = BandPad(M), Ds = BandSlotSize(M), w = width, S = sign;
  internal::SgmGroupRows rows(buffer, w, Ds);
  std::uint16_t* const hmin = rows.hmin;
  // The band size each slot holds (its planes beyond it are 0xFFFF), same row order as the slots.
  std::uint16_t* sizes = rows.end;
  std::uint16_t* hsize = sizes;
  std::uint16_t* sprev[3] = {sizes + w, sizes + 2 * w, sizes + 3 * w};
  std::uint16_t* scur[3] = {sizes + 4 * w, sizes + 5 * w, sizes + 6 * w};
  if (row_begin == 0) ResetBandGroupBuffer(buffer, rows.hmin, rows.zero, sizes, M, pad, w);
  const auto next_row = [&] {
    rows.NextRow();
    for (int j = 0; j < 3; ++j) std::swap(sprev[j], scur[j]);
  };
  if (row_begin % 2 != 0) next_row();
  const __m256i p1v = _mm256_set1_epi16(static_cast<short>(params.p1_half_bits));
  const __m256i infinite = _mm256_set1_epi16(-1);
  const std::uint16_t* first = bands.first.data();

  for (int yi = row_begin; yi < row_end; ++yi) {
    const int y = S > 0 ? yi : height - 1 - yi;
    const bool has_row = yi > 0;
    const std::size_t row_i = static_cast<std::size_t>(y) * w;
    const std::size_t prev_row_i = has_row ? static_cast<std::size_t>(y - S) * w : row_i;
    for (int xi = 0; xi < w; ++xi) {
      const int x = S > 0 ? xi : w - 1 - xi;
      const std::size_t i = row_i + x;
      const int n = bands.count[i], o = first[i];
      const std::uint8_t* c = cost + bands.start[i];
      const int p2 =
          (line_mask != nullptr && line_mask[i] != 0) ? params.p1_half_bits : params.p2_half_bits;
      // Predecessors of the 4 paths: (x - S, y), (x - S, y - S), (x, y - S), (x + S, y - S),
      // each read at the current band's planes (start shifted by the band difference).
      const internal::SgmGroupRows::Predecessors q = rows.At(x, S, w, has_row, Ds, pad);
      const std::uint16_t* pr[4];
      for (int j = 0; j < 4; ++j) {
        const int c = q.column[j];
        pr[j] = c < 0 ? q.slot[j]
                      : q.slot[j] + ClampShift(o - first[(j == 0 ? row_i : prev_row_i) + c], M);
      }
      const std::uint16_t* pm = q.min;
      std::uint16_t* const* out = q.out;
      std::uint16_t* out_size[4] = {hsize + x, scur[0] + x, scur[1] + x, scur[2] + x};
      __m256i mins[4], mp[4], mp2[4];
      for (int j = 0; j < 4; ++j) {
        mins[j] = infinite;
        mp[j] = _mm256_set1_epi16(static_cast<short>(pm[j]));
        mp2[j] = _mm256_set1_epi16(static_cast<short>(pm[j] + p2));
      }
      std::uint16_t* s = sum + bands.start[i];
      for (int k = 0; k < n; k += 16) {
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
      // A slot that held a longer band: its planes beyond this band become infinite again.
      for (int j = 0; j < 4; ++j) {
        for (int k = n; k < *out_size[j]; k += 16) {
          _mm256_storeu_si256(reinterpret_cast<__m256i*>(out[j] + k), infinite);
        }
        *out_size[j] = static_cast<std::uint16_t>(n);
      }
      hmin[x] = internal::HorizontalMin16(mins[0]);
      for (int j = 0; j < 3; ++j) rows.mcur[j][x] = internal::HorizontalMin16(mins[j + 1]);
    }
    next_row();
  }
}

}  // namespace skysweep::depth

SKYSWEEP_TARGET_END
