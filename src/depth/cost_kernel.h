// Shared scalar pieces of the warp + cost stage (see stages.h for the exact arithmetic). Internal
// linkage and no std:: templates: included by the baseline and, inside their target regions
// (simd_target.h), by the AVX2 / AVX-512 files.
#pragma once

#include <cstdint>

#include "depth/stages.h"

namespace skysweep::depth::internal {

// Row constants rc[v][k][p] (k: 0 = ru, 1 = rv, 2 = rw) of row y for all views and planes.
// Layout: rc[(v * 3 + k) * stride + p], stride = padded plane count.
static inline void CostRowConstants(const WarpTable& t, int y, int stride, float* rc) {
  const float yc = static_cast<float>(y) + 0.5f;
  for (int v = 0; v < 4; ++v) {
    const auto& h = t.h[v];
    for (int p = 0; p < stride; ++p) {
      const float a = h[1][p] * yc;
      const float b = h[4][p] * yc;
      const float c = h[7][p] * yc;
      rc[(v * 3 + 0) * stride + p] = a + h[2][p];
      rc[(v * 3 + 1) * stride + p] = b + h[5][p];
      rc[(v * 3 + 2) * stride + p] = c + h[8][p];
    }
  }
}

// Hamming cost of one view (0..62) or kMissing.
static inline std::uint8_t ViewCost(const CostInput& in, int v, int p, float xc, float ru,
                                    float rv, float rw, std::uint64_t ref) {
  const auto& h = in.warps->h[v];
  const float a = h[0][p] * xc;
  const float b = h[3][p] * xc;
  const float c = h[6][p] * xc;
  const float nu = a + ru, nv = b + rv, nw = c + rw;
  const float rw_inv = 1.0f / nw;
  const float u = nu * rw_inv, vv = nv * rw_inv;
  if (!(nw > 0.0f) || !(u >= 0.0f) || !(u < static_cast<float>(in.warps->width[v])) ||
      !(vv >= 0.0f) || !(vv < static_cast<float>(in.warps->height[v]))) {
    return kMissing;
  }
  const int iu = static_cast<int>(u), iv = static_cast<int>(vv);
  return static_cast<std::uint8_t>(__builtin_popcountll(ref ^ in.census[v](iu, iv)));
}

static inline std::uint8_t SubsetCost(std::uint8_t a, std::uint8_t b) {
  if (a == kMissing && b == kMissing) return kMissing;
  if (a == kMissing) return static_cast<std::uint8_t>(b + kMissingViewCost);
  if (b == kMissing) return static_cast<std::uint8_t>(a + kMissingViewCost);
  return static_cast<std::uint8_t>(a + b);
}

static inline std::uint8_t PixelCost(std::uint8_t c0, std::uint8_t c1, std::uint8_t c2,
                                     std::uint8_t c3) {
  // Left subset {ref-1, ref-2} = views {1, 0}; right {ref+1, ref+2} = views {2, 3}.
  const std::uint8_t l = SubsetCost(c1, c0), r = SubsetCost(c2, c3);
  const std::uint8_t m = l < r ? l : r;
  return m == kMissing ? kOutsideCost : m;
}

// Scalar cost of planes [p0, p1) of pixel x in row y (row constants rc as above).
static inline void CostPixelScalar(const CostInput& in, int x, int y, int p0, int p1,
                                   const float* rc, int stride, std::uint8_t* out) {
  const float xc = static_cast<float>(x) + 0.5f;
  const std::uint64_t ref = in.ref_census(x, y);
  for (int p = p0; p < p1; ++p) {
    std::uint8_t c[4];
    for (int v = 0; v < 4; ++v) {
      c[v] = ViewCost(in, v, p, xc, rc[(v * 3 + 0) * stride + p], rc[(v * 3 + 1) * stride + p],
                      rc[(v * 3 + 2) * stride + p], ref);
    }
    out[p] = PixelCost(c[0], c[1], c[2], c[3]);
  }
}

}  // namespace skysweep::depth::internal
