// AVX-512 (F, BW, VL, VPOPCNTDQ) warp + cost kernel: 16 planes of one pixel per iteration, the
// matching descriptors fetched from a 16-descriptor window by permutes where the 16 samples fit
// in one, else by 64-bit gathers (32-bit indices where the array allows); Hamming distance by
// vpopcntq.
// Bit-identical to CostVolumeReference (same float operations in the same order, no FMA).
// GCC 12 false positive inside avx512fintrin.h (_mm512_undefined_* in the gather / convert).
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

#include <vector>

#include "simd_target.h"
#include "stages.h"

// Everything below is compiled for AVX-512 only (simd_target.h); the headers above stay baseline.
SKYSWEEP_TARGET_AVX512_BEGIN
#include "cost_kernel.h"
#include "cost_simd.h"

namespace skysweep::depth {
namespace {

// 16 view costs (bytes, kMissing where invalid) of planes [p, p + 16).
struct ViewConst {
  __m512 width, height;
  __m512i stride;  // 8 x int64
  const long long* base;
  // The descriptors as one int32-indexable array of `elements` (stride * height below 2^31):
  // the window path and 32-bit gather indices. Otherwise 64-bit gather indices.
  bool int32_index = false;
  int stride32 = 0;
  long long elements = 0;
};

// The descriptors at 16 element indices (valid lanes; the others are don't-care).
// The 16 samples of a pixel's consecutive planes lie on a short piece of its epipolar line; where
// they fall within 16 consecutive descriptors (the same row, mostly), two loads and two
// cross-lane permutes fetch them instead of two 8-element gathers (a third less time for the
// stage benchmark's cost volume).
// Full (unmasked) loads inside the array only: masked loads of unmapped lanes are slow on some
// CPUs even when suppressed.
inline void FetchDescriptors(const ViewConst& vc, __mmask16 valid, __m512i iu, __m512i iv,
                             __m512i* g0, __m512i* g1) {
  if (vc.int32_index) {
    const __m512i idx =
        _mm512_add_epi32(_mm512_mullo_epi32(iv, _mm512_set1_epi32(vc.stride32)), iu);
    // Along a plane set the samples move monotonically, so the window starts at the first or the
    // last valid sample; the compare below checks that every valid sample is inside it.
    alignas(64) int lanes[16];
    _mm512_store_si512(lanes, idx);
    const int first = lanes[__builtin_ctz(valid)], last = lanes[31 - __builtin_clz(valid)];
    const int lo = first < last ? first : last;
    const __m512i rel = _mm512_sub_epi32(idx, _mm512_set1_epi32(lo));
    if (_mm512_mask_cmpge_epu32_mask(valid, rel, _mm512_set1_epi32(16)) == 0 &&
        lo + 16 <= vc.elements) {
      const __m512i w0 = _mm512_loadu_si512(vc.base + lo);
      const __m512i w1 = _mm512_loadu_si512(vc.base + lo + 8);
      *g0 = _mm512_permutex2var_epi64(w0, _mm512_cvtepu32_epi64(_mm512_castsi512_si256(rel)), w1);
      *g1 = _mm512_permutex2var_epi64(w0, _mm512_cvtepu32_epi64(_mm512_extracti64x4_epi64(rel, 1)),
                                      w1);
      return;
    }
    *g0 = _mm512_mask_i32gather_epi64(_mm512_setzero_si512(), valid & 0xFF,
                                      _mm512_castsi512_si256(idx), vc.base, 8);
    *g1 = _mm512_mask_i32gather_epi64(_mm512_setzero_si512(), valid >> 8,
                                      _mm512_extracti64x4_epi64(idx, 1), vc.base, 8);
    return;
  }
  // Element index iv * stride + iu in 64 bits, as the scalar path's ptrdiff_t: above 2^31
  // descriptors an int32 index would wrap. iu, iv and the stride are non-negative int32, so the
  // unsigned 32 x 32 -> 64 multiply is exact.
  const auto index64 = [&](__m256i iu8, __m256i iv8) {
    return _mm512_add_epi64(_mm512_mul_epu32(_mm512_cvtepu32_epi64(iv8), vc.stride),
                            _mm512_cvtepu32_epi64(iu8));
  };
  const __m512i idx0 = index64(_mm512_castsi512_si256(iu), _mm512_castsi512_si256(iv));
  const __m512i idx1 = index64(_mm512_extracti64x4_epi64(iu, 1), _mm512_extracti64x4_epi64(iv, 1));
  *g0 = _mm512_mask_i64gather_epi64(_mm512_setzero_si512(), valid & 0xFF, idx0, vc.base, 8);
  *g1 = _mm512_mask_i64gather_epi64(_mm512_setzero_si512(), valid >> 8, idx1, vc.base, 8);
}

inline __m128i ViewCost16(const CostInput& in, const ViewConst& vc, int v, int p, __m512 xc,
                          const float* rc, int stride, __m512i ref) {
  __m512 u, vv, nw;
  internal::WarpPlanes(in, v, p, xc, rc, stride, &u, &vv, &nw);
  const __m512 zero = _mm512_setzero_ps();
  __mmask16 valid = _mm512_cmp_ps_mask(nw, zero, _CMP_GT_OQ);
  valid &= _mm512_cmp_ps_mask(u, zero, _CMP_GE_OQ);
  valid &= _mm512_cmp_ps_mask(vv, zero, _CMP_GE_OQ);
  valid &= _mm512_cmp_ps_mask(u, vc.width, _CMP_LT_OQ);
  valid &= _mm512_cmp_ps_mask(vv, vc.height, _CMP_LT_OQ);
  const __m128i missing = _mm_set1_epi8(static_cast<char>(kMissing));
  if (valid == 0) return missing;
  const __m512i iu = _mm512_maskz_cvttps_epi32(valid, u);
  const __m512i iv = _mm512_maskz_cvttps_epi32(valid, vv);
  __m512i g0, g1;
  FetchDescriptors(vc, valid, iu, iv, &g0, &g1);
  const __m512i c0 = _mm512_popcnt_epi64(_mm512_xor_si512(g0, ref));
  const __m512i c1 = _mm512_popcnt_epi64(_mm512_xor_si512(g1, ref));
  const __m128i b = _mm_unpacklo_epi64(_mm512_cvtepi64_epi8(c0), _mm512_cvtepi64_epi8(c1));
  return _mm_mask_blend_epi8(valid, missing, b);
}

}  // namespace

void CostRowsAvx512(const CostInput& in, const PixelRect& rect, int y0, int y1,
                    std::uint8_t* cost) {
  ViewConst vc[4];
  for (int v = 0; v < 4; ++v) {
    vc[v].width = _mm512_set1_ps(static_cast<float>(in.warps->width[v]));
    vc[v].height = _mm512_set1_ps(static_cast<float>(in.warps->height[v]));
    vc[v].stride = _mm512_set1_epi64(static_cast<long long>(in.census[v].stride));
    vc[v].base = reinterpret_cast<const long long*>(in.census[v].data);
    vc[v].elements = static_cast<long long>(in.census[v].stride) * in.census[v].height;
    vc[v].int32_index = vc[v].elements <= 0x7FFFFFFF;
    vc[v].stride32 = static_cast<int>(in.census[v].stride);
  }
  const auto blocks = [&in, &vc](int x, std::uint64_t ref_bits, const float* rc, int stride, int p0,
                                 int p1, std::uint8_t* out) {
    const __m512 xc = _mm512_set1_ps(static_cast<float>(x) + 0.5f);
    const __m512i ref = _mm512_set1_epi64(static_cast<long long>(ref_bits));
    for (int p = p0; p < p1; p += 16) {
      const __m128i c0 = ViewCost16(in, vc[0], 0, p, xc, rc, stride, ref);
      const __m128i c1 = ViewCost16(in, vc[1], 1, p, xc, rc, stride, ref);
      const __m128i c2 = ViewCost16(in, vc[2], 2, p, xc, rc, stride, ref);
      const __m128i c3 = ViewCost16(in, vc[3], 3, p, xc, rc, stride, ref);
      _mm_storeu_si128(reinterpret_cast<__m128i*>(out + (p - p0)),
                       internal::PixelCost16(c0, c1, c2, c3));
    }
  };
  internal::CostRowsSimd<16>(in, rect, y0, y1, cost, blocks);
}

}  // namespace skysweep::depth

SKYSWEEP_TARGET_END
