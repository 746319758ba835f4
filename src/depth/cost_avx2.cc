// AVX2 warp + cost kernel: 8 planes of one pixel per iteration, 64-bit gathers (32-bit indices
// where the descriptor array allows, else 64-bit), Hamming distance
// by the nibble-LUT popcount. Bit-identical to CostVolumeReference (same float operations).

#include <vector>

#include "simd_target.h"
#include "stages.h"

// Everything below is compiled for AVX2 only (simd_target.h); the headers above stay baseline.
SKYSWEEP_TARGET_AVX2_BEGIN
#include "cost_kernel.h"
#include "cost_simd.h"

namespace skysweep::depth {
namespace {

inline __m256i Popcount64(__m256i x) {
  const __m256i lut = _mm256_setr_epi8(0, 1, 1, 2, 1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4, 0, 1, 1, 2,
                                       1, 2, 2, 3, 1, 2, 2, 3, 2, 3, 3, 4);
  const __m256i low = _mm256_set1_epi8(0x0F);
  const __m256i lo = _mm256_and_si256(x, low);
  const __m256i hi = _mm256_and_si256(_mm256_srli_epi16(x, 4), low);
  const __m256i cnt = _mm256_add_epi8(_mm256_shuffle_epi8(lut, lo), _mm256_shuffle_epi8(lut, hi));
  return _mm256_sad_epu8(cnt, _mm256_setzero_si256());
}

// All bits set in the lanes whose warped point (u, vv, w: WarpPlanes) lies inside view v's image.
inline __m256 InsideView8(const CostInput& in, int v, __m256 u, __m256 vv, __m256 w) {
  const __m256 zero = _mm256_setzero_ps();
  __m256 valid = _mm256_cmp_ps(w, zero, _CMP_GT_OQ);
  valid = _mm256_and_ps(valid, _mm256_cmp_ps(u, zero, _CMP_GE_OQ));
  valid = _mm256_and_ps(valid, _mm256_cmp_ps(vv, zero, _CMP_GE_OQ));
  valid = _mm256_and_ps(
      valid, _mm256_cmp_ps(u, _mm256_set1_ps(static_cast<float>(in.warps->width[v])), _CMP_LT_OQ));
  valid = _mm256_and_ps(
      valid,
      _mm256_cmp_ps(vv, _mm256_set1_ps(static_cast<float>(in.warps->height[v])), _CMP_LT_OQ));
  return valid;
}

// The 8 costs in the low 8 bytes of b, kMissing in the lanes where vmask is clear.
inline __m128i MissingWhereInvalid8(__m128i b, __m256i vmask) {
  const __m128i inv32 = _mm_xor_si128(
      _mm_packs_epi32(_mm256_castsi256_si128(vmask), _mm256_extracti128_si256(vmask, 1)),
      _mm_set1_epi32(-1));
  const __m128i inv8 = _mm_packs_epi16(inv32, inv32);
  return _mm_or_si128(b, inv8);
}

// 8 view costs in the low 8 bytes (kMissing where invalid) of planes [p, p + 8).
inline __m128i ViewCost8(const CostInput& in, int v, int p, __m256 xc, const float* rc, int stride,
                         __m256i ref, bool int32_index) {
  __m256 u, vv, nw;
  internal::WarpPlanes(in, v, p, xc, rc, stride, &u, &vv, &nw);
  const __m256i vmask = _mm256_castps_si256(InsideView8(in, v, u, vv, nw));
  const __m256i iu = _mm256_and_si256(_mm256_cvttps_epi32(u), vmask);
  const __m256i iv = _mm256_and_si256(_mm256_cvttps_epi32(vv), vmask);
  const long long* base = reinterpret_cast<const long long*>(in.census[v].data);
  const __m256i m0 = _mm256_cvtepi32_epi64(_mm256_castsi256_si128(vmask));
  const __m256i m1 = _mm256_cvtepi32_epi64(_mm256_extracti128_si256(vmask, 1));
  __m256i g0, g1;
  if (int32_index) {
    // iv * stride + iu fits in int32 (the whole array does): one multiply, 32-bit gathers.
    const __m256i idx = _mm256_add_epi32(
        _mm256_mullo_epi32(iv, _mm256_set1_epi32(static_cast<int>(in.census[v].stride))), iu);
    g0 = _mm256_mask_i32gather_epi64(_mm256_setzero_si256(), base, _mm256_castsi256_si128(idx), m0,
                                     8);
    g1 = _mm256_mask_i32gather_epi64(_mm256_setzero_si256(), base, _mm256_extracti128_si256(idx, 1),
                                     m1, 8);
  } else {
    // Element index iv * stride + iu in 64 bits, as the scalar path's ptrdiff_t: above 2^31
    // descriptors an int32 index would wrap. iu, iv and the stride are non-negative int32, so
    // the unsigned 32 x 32 -> 64 multiply is exact.
    const __m256i stride64 = _mm256_set1_epi64x(static_cast<long long>(in.census[v].stride));
    const auto index64 = [&](__m128i iu4, __m128i iv4) {
      return _mm256_add_epi64(_mm256_mul_epu32(_mm256_cvtepu32_epi64(iv4), stride64),
                              _mm256_cvtepu32_epi64(iu4));
    };
    const __m256i idx0 = index64(_mm256_castsi256_si128(iu), _mm256_castsi256_si128(iv));
    const __m256i idx1 = index64(_mm256_extracti128_si256(iu, 1), _mm256_extracti128_si256(iv, 1));
    g0 = _mm256_mask_i64gather_epi64(_mm256_setzero_si256(), base, idx0, m0, 8);
    g1 = _mm256_mask_i64gather_epi64(_mm256_setzero_si256(), base, idx1, m1, 8);
  }
  const __m256i c0 = Popcount64(_mm256_xor_si256(g0, ref));
  const __m256i c1 = Popcount64(_mm256_xor_si256(g1, ref));
  const __m256i even = _mm256_setr_epi32(0, 2, 4, 6, 1, 3, 5, 7);
  const __m128i p0 = _mm256_castsi256_si128(_mm256_permutevar8x32_epi32(c0, even));
  const __m128i p1 = _mm256_castsi256_si128(_mm256_permutevar8x32_epi32(c1, even));
  const __m128i w16 = _mm_packus_epi32(p0, p1);
  return MissingWhereInvalid8(_mm_packus_epi16(w16, w16), vmask);
}

// Popcount of (census[idx] ^ ref) for the 8 int32 element indices `idx` (all valid), as int32.
inline __m256i GatherCost8(const long long* base, __m256i idx, __m256i ref) {
  const __m256i i0 = _mm256_cvtepi32_epi64(_mm256_castsi256_si128(idx));
  const __m256i i1 = _mm256_cvtepi32_epi64(_mm256_extracti128_si256(idx, 1));
  const __m256i g0 = _mm256_i64gather_epi64(base, i0, 8);
  const __m256i g1 = _mm256_i64gather_epi64(base, i1, 8);
  const __m256i c0 = Popcount64(_mm256_xor_si256(g0, ref));  // counts in the low 32 bits
  const __m256i c1 = Popcount64(_mm256_xor_si256(g1, ref));
  const __m256i even = _mm256_setr_epi32(0, 2, 4, 6, 1, 3, 5, 7);
  return _mm256_permute2x128_si256(_mm256_permutevar8x32_epi32(c0, even),
                                   _mm256_permutevar8x32_epi32(c1, even), 0x20);
}

// Bilinear sampling (stages.h): 8 view costs in the low 8 bytes (kMissing where invalid).
inline __m128i ViewCost8Bilinear(const CostInput& in, int v, int p, __m256 xc, const float* rc,
                                 int stride, __m256i ref, bool /*int32_index: always*/) {
  __m256 u, vv, nw;
  internal::WarpPlanes(in, v, p, xc, rc, stride, &u, &vv, &nw);
  const int w = in.warps->width[v], hgt = in.warps->height[v];
  const __m256 valid = InsideView8(in, v, u, vv, nw);
  const __m256i vmask = _mm256_castps_si256(valid);
  // Invalid lanes sample pixel (0, 0) (their result is replaced by kMissing).
  const __m256 half = _mm256_set1_ps(0.5f), one = _mm256_set1_ps(1.0f);
  const __m256 ub = _mm256_and_ps(_mm256_sub_ps(u, half), valid);
  const __m256 vb = _mm256_and_ps(_mm256_sub_ps(vv, half), valid);
  const __m256i ione = _mm256_set1_epi32(1);
  const __m256i x0 = _mm256_sub_epi32(_mm256_cvttps_epi32(_mm256_add_ps(ub, one)), ione);
  const __m256i y0 = _mm256_sub_epi32(_mm256_cvttps_epi32(_mm256_add_ps(vb, one)), ione);
  const __m256 fx = _mm256_sub_ps(ub, _mm256_cvtepi32_ps(x0));
  const __m256 fy = _mm256_sub_ps(vb, _mm256_cvtepi32_ps(y0));
  const __m256i izero = _mm256_setzero_si256();
  const __m256i xa = _mm256_max_epi32(x0, izero), ya = _mm256_max_epi32(y0, izero);
  const __m256i xb = _mm256_min_epi32(_mm256_add_epi32(x0, ione), _mm256_set1_epi32(w - 1));
  const __m256i yb = _mm256_min_epi32(_mm256_add_epi32(y0, ione), _mm256_set1_epi32(hgt - 1));
  // int32 element indices: the engine's images are far below 2^31 descriptors (CheckInput).
  const __m256i st = _mm256_set1_epi32(static_cast<int>(in.census[v].stride));
  const __m256i ra = _mm256_mullo_epi32(ya, st), rb = _mm256_mullo_epi32(yb, st);
  const long long* base = reinterpret_cast<const long long*>(in.census[v].data);
  const __m256 c00 = _mm256_cvtepi32_ps(GatherCost8(base, _mm256_add_epi32(ra, xa), ref));
  const __m256 c10 = _mm256_cvtepi32_ps(GatherCost8(base, _mm256_add_epi32(ra, xb), ref));
  const __m256 c01 = _mm256_cvtepi32_ps(GatherCost8(base, _mm256_add_epi32(rb, xa), ref));
  const __m256 c11 = _mm256_cvtepi32_ps(GatherCost8(base, _mm256_add_epi32(rb, xb), ref));
  const __m256 top = _mm256_add_ps(c00, _mm256_mul_ps(fx, _mm256_sub_ps(c10, c00)));
  const __m256 bottom = _mm256_add_ps(c01, _mm256_mul_ps(fx, _mm256_sub_ps(c11, c01)));
  const __m256 c = _mm256_add_ps(top, _mm256_mul_ps(fy, _mm256_sub_ps(bottom, top)));
  const __m256i ci = _mm256_cvttps_epi32(_mm256_add_ps(c, half));
  const __m128i w16 = _mm_packus_epi32(_mm256_castsi256_si128(ci), _mm256_extracti128_si256(ci, 1));
  return MissingWhereInvalid8(_mm_packus_epi16(w16, w16), vmask);
}

// The row loop, instantiated per sampling mode so the view-cost function is inlined.
template <bool kBilinear>
void CostRows(const CostInput& in, const PixelRect& rect, int y0, int y1, std::uint8_t* cost) {
  // Every view's descriptors int32-indexable (CostVolume checks this for bilinear sampling).
  bool int32_index = true;
  for (int v = 0; v < 4; ++v)
    int32_index &= static_cast<long long>(in.census[v].stride) * in.census[v].height <= 0x7FFFFFFF;
  const auto blocks = [&in, int32_index](int x, std::uint64_t ref_bits, const float* rc, int stride,
                                         int p0, int p1, std::uint8_t* out) {
    const __m256 xc = _mm256_set1_ps(static_cast<float>(x) + 0.5f);
    const __m256i ref = _mm256_set1_epi64x(static_cast<long long>(ref_bits));
    for (int p = p0; p < p1; p += 8) {
      constexpr auto view_cost = kBilinear ? ViewCost8Bilinear : ViewCost8;
      const __m128i c0 = view_cost(in, 0, p, xc, rc, stride, ref, int32_index);
      const __m128i c1 = view_cost(in, 1, p, xc, rc, stride, ref, int32_index);
      const __m128i c2 = view_cost(in, 2, p, xc, rc, stride, ref, int32_index);
      const __m128i c3 = view_cost(in, 3, p, xc, rc, stride, ref, int32_index);
      _mm_storel_epi64(reinterpret_cast<__m128i*>(out + (p - p0)),
                       internal::PixelCost16(c0, c1, c2, c3));
    }
  };
  internal::CostRowsSimd<8>(in, rect, y0, y1, cost, blocks);
}

}  // namespace

void CostRowsAvx2(const CostInput& in, const PixelRect& rect, int y0, int y1, std::uint8_t* cost) {
  if (in.bilinear) {
    CostRows<true>(in, rect, y0, y1, cost);
  } else {
    CostRows<false>(in, rect, y0, y1, cost);
  }
}

}  // namespace skysweep::depth

SKYSWEEP_TARGET_END
