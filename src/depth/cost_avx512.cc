// AVX-512 (F, BW, VL, VPOPCNTDQ) warp + cost kernel: 16 planes of one pixel per iteration, the
// matching descriptors fetched by 64-bit gathers (64-bit indices), Hamming distance by vpopcntq.
// Bit-identical to CostVolumeReference (same float operations in the same order, no FMA).
// GCC 12 false positive inside avx512fintrin.h (_mm512_undefined_* in the gather / convert).
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

#include <vector>

#include "depth/simd_target.h"
#include "depth/stages.h"

// Everything below is compiled for AVX-512 only (simd_target.h); the headers above stay baseline.
SKYSWEEP_TARGET_AVX512_BEGIN
#include "depth/cost_kernel.h"

namespace skysweep::depth {
namespace {

// 16 view costs (bytes, kMissing where invalid) of planes [p, p + 16).
struct ViewConst {
  __m512 width, height;
  __m512i stride;  // 8 x int64
  const long long* base;
};

inline __m128i ViewCost16(const CostInput& in, const ViewConst& vc, int v, int p, __m512 xc,
                          const float* rc, int stride, __m512i ref) {
  const auto& h = in.warps->h[v];
  const __m512 nu = _mm512_add_ps(_mm512_mul_ps(_mm512_loadu_ps(h[0].data() + p), xc),
                                  _mm512_loadu_ps(rc + (v * 3 + 0) * stride + p));
  const __m512 nv = _mm512_add_ps(_mm512_mul_ps(_mm512_loadu_ps(h[3].data() + p), xc),
                                  _mm512_loadu_ps(rc + (v * 3 + 1) * stride + p));
  const __m512 nw = _mm512_add_ps(_mm512_mul_ps(_mm512_loadu_ps(h[6].data() + p), xc),
                                  _mm512_loadu_ps(rc + (v * 3 + 2) * stride + p));
  const __m512 inv = _mm512_div_ps(_mm512_set1_ps(1.0f), nw);
  const __m512 u = _mm512_mul_ps(nu, inv);
  const __m512 vv = _mm512_mul_ps(nv, inv);
  const __m512 zero = _mm512_setzero_ps();
  __mmask16 valid = _mm512_cmp_ps_mask(nw, zero, _CMP_GT_OQ);
  valid &= _mm512_cmp_ps_mask(u, zero, _CMP_GE_OQ);
  valid &= _mm512_cmp_ps_mask(vv, zero, _CMP_GE_OQ);
  valid &= _mm512_cmp_ps_mask(u, vc.width, _CMP_LT_OQ);
  valid &= _mm512_cmp_ps_mask(vv, vc.height, _CMP_LT_OQ);
  const __m512i iu = _mm512_maskz_cvttps_epi32(valid, u);
  const __m512i iv = _mm512_maskz_cvttps_epi32(valid, vv);
  // Element index iv * stride + iu in 64 bits, as the scalar path's ptrdiff_t: above 2^31
  // descriptors an int32 index would wrap. iu, iv and the stride are non-negative int32, so the
  // unsigned 32 x 32 -> 64 multiply is exact.
  const auto index64 = [&](__m256i iu8, __m256i iv8) {
    return _mm512_add_epi64(_mm512_mul_epu32(_mm512_cvtepu32_epi64(iv8), vc.stride),
                            _mm512_cvtepu32_epi64(iu8));
  };
  const __m512i idx0 = index64(_mm512_castsi512_si256(iu), _mm512_castsi512_si256(iv));
  const __m512i idx1 = index64(_mm512_extracti64x4_epi64(iu, 1), _mm512_extracti64x4_epi64(iv, 1));
  const long long* base = vc.base;
  const __m512i g0 =
      _mm512_mask_i64gather_epi64(_mm512_setzero_si512(), valid & 0xFF, idx0, base, 8);
  const __m512i g1 = _mm512_mask_i64gather_epi64(_mm512_setzero_si512(), valid >> 8, idx1, base, 8);
  const __m512i c0 = _mm512_popcnt_epi64(_mm512_xor_si512(g0, ref));
  const __m512i c1 = _mm512_popcnt_epi64(_mm512_xor_si512(g1, ref));
  const __m128i b = _mm_unpacklo_epi64(_mm512_cvtepi64_epi8(c0), _mm512_cvtepi64_epi8(c1));
  return _mm_mask_blend_epi8(valid, _mm_set1_epi8(static_cast<char>(kMissing)), b);
}

inline __m128i Subset16(__m128i a, __m128i b) {
  const __m128i m = _mm_set1_epi8(static_cast<char>(kMissing));
  const __m128i ma = _mm_cmpeq_epi8(a, m), mb = _mm_cmpeq_epi8(b, m);
  __m128i s = _mm_add_epi8(a, b);
  const __m128i missing_view = _mm_set1_epi8(static_cast<char>(kMissingViewCost));
  s = _mm_blendv_epi8(s, _mm_add_epi8(b, missing_view), ma);
  s = _mm_blendv_epi8(s, _mm_add_epi8(a, missing_view), mb);
  return _mm_or_si128(s, _mm_and_si128(ma, mb));
}

}  // namespace

void CostRowsAvx512(const CostInput& in, const PixelRect& rect, int y0, int y1,
                    std::uint8_t* cost) {
  const int stride = static_cast<int>(in.warps->h[0][0].size());
  std::vector<float> rc(12 * stride);
  const __m128i m = _mm_set1_epi8(static_cast<char>(kMissing));
  const __m128i outside = _mm_set1_epi8(static_cast<char>(kOutsideCost));
  ViewConst vc[4];
  for (int v = 0; v < 4; ++v) {
    vc[v].width = _mm512_set1_ps(static_cast<float>(in.warps->width[v]));
    vc[v].height = _mm512_set1_ps(static_cast<float>(in.warps->height[v]));
    vc[v].stride = _mm512_set1_epi64(static_cast<long long>(in.census[v].stride));
    vc[v].base = reinterpret_cast<const long long*>(in.census[v].data);
  }
  for (int y = y0; y < y1; ++y) {
    internal::CostRowConstants(*in.warps, y, stride, rc.data());
    const std::uint64_t* ref_row = in.ref_census.Row(y);
    for (int x = rect.x0; x < rect.x1; ++x) {
      const float xcs = static_cast<float>(x) + 0.5f;
      const __m512 xc = _mm512_set1_ps(xcs);
      const __m512i ref = _mm512_set1_epi64(static_cast<long long>(ref_row[x]));
      const internal::PixelPlanes pp = internal::PixelPlanesOf(in, rect, x, y, cost);
      std::uint8_t* out = pp.out;
      const int first = pp.first, count = pp.count, P16 = count / 16 * 16;
      for (int k = 0; k < P16; k += 16) {
        const int p = first + k;
        const __m128i c0 = ViewCost16(in, vc[0], 0, p, xc, rc.data(), stride, ref);
        const __m128i c1 = ViewCost16(in, vc[1], 1, p, xc, rc.data(), stride, ref);
        const __m128i c2 = ViewCost16(in, vc[2], 2, p, xc, rc.data(), stride, ref);
        const __m128i c3 = ViewCost16(in, vc[3], 3, p, xc, rc.data(), stride, ref);
        __m128i c = _mm_min_epu8(Subset16(c1, c0), Subset16(c2, c3));
        c = _mm_blendv_epi8(c, outside, _mm_cmpeq_epi8(c, m));
        _mm_storeu_si128(reinterpret_cast<__m128i*>(out + k), c);
      }
      if (P16 < count) {
        internal::CostPixelScalar(in, x, y, first + P16, first + count, rc.data(), stride,
                                  out + P16);
      }
    }
  }
}

}  // namespace skysweep::depth

SKYSWEEP_TARGET_END
