// Shared pieces of the SIMD warp + cost kernels (cost_avx2.cc: 8 planes per vector,
// cost_avx512.cc: 16): the row loop around their vector blocks, the warp of a pixel centre into
// one view for consecutive planes, and the subset rule on 16 bytes of view costs (stages.h).
// Internal linkage, the templates' instantiations included: include inside a target region only
// (simd_target.h), after the baseline headers (stages.h, <vector>) and cost_kernel.h.
#pragma once

#include <immintrin.h>

#include <cstdint>
#include <vector>

#include "cost_kernel.h"
#include "stages.h"

namespace skysweep::depth::internal {
namespace {

// Rows [y0, y1) of `rect` into `cost` (CostRowsAvx2's contract): per pixel, the planes up to the
// last multiple of kLanes by blocks(x, ref, rc, stride, p0, p1, out), which writes the costs of
// planes [p0, p1) to out[0, p1 - p0) (ref: the pixel's descriptor; rc, stride: the row constants
// of CostRowConstants), the rest by CostPixelScalar.
template <int kLanes, typename Blocks>
void CostRowsSimd(const CostInput& in, const PixelRect& rect, int y0, int y1, std::uint8_t* cost,
                  const Blocks& blocks) {
  const int stride = static_cast<int>(in.warps->h[0][0].size());
  std::vector<float> rc(12 * stride);
  for (int y = y0; y < y1; ++y) {
    CostRowConstants(*in.warps, y, stride, rc.data());
    const std::uint64_t* ref_row = in.ref_census.Row(y);
    for (int x = rect.x0; x < rect.x1; ++x) {
      const PixelPlanes pp = PixelPlanesOf(in, rect, x, y, cost);
      const int vector_count = pp.count / kLanes * kLanes;
      blocks(x, ref_row[x], rc.data(), stride, pp.first, pp.first + vector_count, pp.out);
      if (vector_count < pp.count) {
        CostPixelScalar(in, x, y, pp.first + vector_count, pp.first + pp.count, rc.data(), stride,
                        pp.out + vector_count);
      }
    }
  }
}

// V: __m256 or __m512, deduced from the arguments (naming __m256 itself as a template argument
// would drop its may_alias attribute, -Wignored-attributes). Their element-wise operators (GCC /
// Clang vector extensions) compile to the instructions of that width; -ffp-contract=off keeps
// a * b + c two roundings, as in the scalar reference.
template <typename V>
inline V LoadFloats(const float* p) {
  V v;
  __builtin_memcpy(&v, p, sizeof(V));
  return v;
}

// Pixel centre xc (broadcast) of the row whose constants are rc (CostRowConstants) warped into
// view v at the planes [p, p + lanes): the point (*u, *vv), valid where its homogeneous coordinate
// *w > 0. The float operations of ViewCost (cost_kernel.h) in the same order.
template <typename V>
inline void WarpPlanes(const CostInput& in, int v, int p, V xc, const float* rc, int stride, V* u,
                       V* vv, V* w) {
  const auto& h = in.warps->h[v];
  const V nu = LoadFloats<V>(h[0].data() + p) * xc + LoadFloats<V>(rc + (v * 3 + 0) * stride + p);
  const V nv = LoadFloats<V>(h[3].data() + p) * xc + LoadFloats<V>(rc + (v * 3 + 1) * stride + p);
  const V nw = LoadFloats<V>(h[6].data() + p) * xc + LoadFloats<V>(rc + (v * 3 + 2) * stride + p);
  const V inv = 1.0f / nw;
  *u = nu * inv;
  *vv = nv * inv;
  *w = nw;
}

// The cost of a subset of two views (a, b: view costs or kMissing, one plane per byte), stages.h.
inline __m128i Subset16(__m128i a, __m128i b) {
  const __m128i m = _mm_set1_epi8(static_cast<char>(kMissing));
  const __m128i ma = _mm_cmpeq_epi8(a, m), mb = _mm_cmpeq_epi8(b, m);
  __m128i s = _mm_add_epi8(a, b);
  const __m128i missing_view = _mm_set1_epi8(static_cast<char>(kMissingViewCost));
  s = _mm_blendv_epi8(s, _mm_add_epi8(b, missing_view), ma);
  s = _mm_blendv_epi8(s, _mm_add_epi8(a, missing_view), mb);
  return _mm_or_si128(s, _mm_and_si128(ma, mb));
}

// The pixel costs from the view costs of views 0..3, one plane per byte (PixelCost, cost_kernel.h).
inline __m128i PixelCost16(__m128i c0, __m128i c1, __m128i c2, __m128i c3) {
  const __m128i m = _mm_set1_epi8(static_cast<char>(kMissing));
  const __m128i outside = _mm_set1_epi8(static_cast<char>(kOutsideCost));
  const __m128i c = _mm_min_epu8(Subset16(c1, c0), Subset16(c2, c3));
  return _mm_blendv_epi8(c, outside, _mm_cmpeq_epi8(c, m));
}

}  // namespace
}  // namespace skysweep::depth::internal
