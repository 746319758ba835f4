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

#include "depth/simd_target.h"
#include "depth/stages.h"

// Everything below is compiled for AVX2 only (simd_target.h); the headers above stay baseline.
SKYSWEEP_TARGET_AVX2_BEGIN

namespace skysweep::depth {
namespace {
inline int BandPad(int band) { return band + 16; }
inline int BandSlotSize(int band) { return band + 2 * BandPad(band); }

inline std::uint16_t HorizontalMin16(__m256i v) {
  const __m128i m = _mm_min_epu16(_mm256_castsi256_si128(v), _mm256_extracti128_si256(v, 1));
  return static_cast<std::uint16_t>(_mm_cvtsi128_si32(_mm_minpos_epu16(m)) & 0xFFFF);
}

inline int ClampShift(int shift, int band) {
  return shift < -(band + 1) ? -(band + 1) : (shift > band + 1 ? band + 1 : shift);
}
}  // namespace

std::size_t SgmBandGroupBufferElements(int width, int max_band) {
  // 1 horizontal row + 3 x 2 rows of slots + the zero slot + 7 rows of minima + 7 rows of the
  // slots' band sizes.
  return static_cast<std::size_t>(7 * width + 1) * BandSlotSize(max_band) + 14 * width + 16;
}

void SgmBandGroupAvx2(const std::uint8_t* cost, const PlaneBands& bands, int width, int height,
                      const std::uint8_t* line_mask, const SgmParams& params, int sign,
                      int row_begin, int row_end, bool accumulate, std::uint16_t* sum,
                      std::uint16_t* buffer) {
  const int M = bands.max_count, pad = BandPad(M), Ds = BandSlotSize(M), w = width, S = sign;
  const std::size_t row = static_cast<std::size_t>(w) * Ds;
  std::uint16_t* hrow = buffer;
  std::uint16_t* prev[3] = {buffer + row, buffer + 2 * row, buffer + 3 * row};
  std::uint16_t* cur[3] = {buffer + 4 * row, buffer + 5 * row, buffer + 6 * row};
  std::uint16_t* zero = buffer + 7 * row;
  std::uint16_t* minima = zero + Ds;
  std::uint16_t* hmin = minima;
  std::uint16_t* mprev[3] = {minima + w, minima + 2 * w, minima + 3 * w};
  std::uint16_t* mcur[3] = {minima + 4 * w, minima + 5 * w, minima + 6 * w};
  // The band size each slot holds (its planes beyond it are 0xFFFF), same row order as above.
  std::uint16_t* sizes = minima + 7 * w;
  std::uint16_t* hsize = sizes;
  std::uint16_t* sprev[3] = {sizes + w, sizes + 2 * w, sizes + 3 * w};
  std::uint16_t* scur[3] = {sizes + 4 * w, sizes + 5 * w, sizes + 6 * w};
  if (row_begin == 0) {
    std::fill(buffer, buffer + static_cast<std::size_t>(7 * w + 1) * Ds, std::uint16_t{0xFFFF});
    std::fill(zero + pad, zero + pad + M, std::uint16_t{0});
    std::fill(sizes, sizes + 7 * w, std::uint16_t{0});
  }
  if (row_begin % 2 != 0) {
    for (int j = 0; j < 3; ++j) {
      std::swap(prev[j], cur[j]);
      std::swap(mprev[j], mcur[j]);
      std::swap(sprev[j], scur[j]);
    }
  }
  const __m256i p1v = _mm256_set1_epi16(static_cast<short>(params.p1_half_bits));
  const __m256i infinite = _mm256_set1_epi16(-1);
  const std::uint16_t* zp = zero + pad;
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
      const bool has_back = xi > 0, has_fwd = xi < w - 1;
      // Predecessors of the 4 paths: (x - S, y), (x - S, y - S), (x, y - S), (x + S, y - S),
      // each read at the current band's planes (start shifted by the band difference).
      const auto at = [&](const std::uint16_t* slots, int px, std::size_t pi) {
        return slots + px * Ds + pad + ClampShift(o - first[pi], M);
      };
      const std::uint16_t* pr[4];
      std::uint16_t pm[4];
      pr[0] = has_back ? at(hrow, x - S, row_i + x - S) : zp;
      pm[0] = has_back ? hmin[x - S] : 0;
      pr[1] = (has_row && has_back) ? at(prev[0], x - S, prev_row_i + x - S) : zp;
      pm[1] = (has_row && has_back) ? mprev[0][x - S] : 0;
      pr[2] = has_row ? at(prev[1], x, prev_row_i + x) : zp;
      pm[2] = has_row ? mprev[1][x] : 0;
      pr[3] = (has_row && has_fwd) ? at(prev[2], x + S, prev_row_i + x + S) : zp;
      pm[3] = (has_row && has_fwd) ? mprev[2][x + S] : 0;
      std::uint16_t* out[4] = {hrow + x * Ds + pad, cur[0] + x * Ds + pad, cur[1] + x * Ds + pad,
                               cur[2] + x * Ds + pad};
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
          const std::uint16_t* p = pr[j] + k;
          const __m256i a = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p));
          const __m256i am = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p - 1));
          const __m256i ap = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p + 1));
          __m256i t = _mm256_min_epu16(_mm256_adds_epu16(am, p1v), _mm256_adds_epu16(ap, p1v));
          t = _mm256_min_epu16(t, a);
          t = _mm256_min_epu16(t, mp2[j]);
          const __m256i l = _mm256_sub_epi16(_mm256_add_epi16(cv, t), mp[j]);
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
      hmin[x] = HorizontalMin16(mins[0]);
      mcur[0][x] = HorizontalMin16(mins[1]);
      mcur[1][x] = HorizontalMin16(mins[2]);
      mcur[2][x] = HorizontalMin16(mins[3]);
    }
    for (int j = 0; j < 3; ++j) {
      std::swap(prev[j], cur[j]);
      std::swap(mprev[j], mcur[j]);
      std::swap(sprev[j], scur[j]);
    }
  }
}

}  // namespace skysweep::depth

SKYSWEEP_TARGET_END
