// Shared scalar pieces of the warp + cost stage (see stages.h for the exact arithmetic). Internal
// linkage and no std:: templates: included by the baseline and, inside their target regions
// (simd_target.h), by the AVX2 / AVX-512 files.
#pragma once

#include <cstdint>

#include "stages.h"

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

// Bilinear interpolation of the Hamming costs of the four pixels around (u, v) (pixel centres at
// i + 0.5, indices clamped into the image), rounded to an integer (stages.h).
static inline std::uint8_t BilinearCost(ImageView<const std::uint64_t> census, int width,
                                        int height, float u, float v, std::uint64_t ref) {
  const float ub = u - 0.5f, vb = v - 0.5f;  // >= -0.5
  const int x0 = static_cast<int>(ub + 1.0f) - 1, y0 = static_cast<int>(vb + 1.0f) - 1;
  const float fx = ub - static_cast<float>(x0), fy = vb - static_cast<float>(y0);
  const int xa = x0 < 0 ? 0 : x0, ya = y0 < 0 ? 0 : y0;
  const int xb = x0 + 1 > width - 1 ? width - 1 : x0 + 1;
  const int yb = y0 + 1 > height - 1 ? height - 1 : y0 + 1;
  const int c00 = __builtin_popcountll(ref ^ census(xa, ya));
  const int c10 = __builtin_popcountll(ref ^ census(xb, ya));
  const int c01 = __builtin_popcountll(ref ^ census(xa, yb));
  const int c11 = __builtin_popcountll(ref ^ census(xb, yb));
  const float top = static_cast<float>(c00) + fx * static_cast<float>(c10 - c00);
  const float bottom = static_cast<float>(c01) + fx * static_cast<float>(c11 - c01);
  const float c = top + fy * (bottom - top);
  return static_cast<std::uint8_t>(static_cast<int>(c + 0.5f));
}

// Hamming cost of one view (0..62) or kMissing.
static inline std::uint8_t ViewCost(const CostInput& in, int v, int p, float xc, float ru, float rv,
                                    float rw, std::uint64_t ref) {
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
  if (!in.bilinear) {
    const int iu = static_cast<int>(u), iv = static_cast<int>(vv);
    return static_cast<std::uint8_t>(__builtin_popcountll(ref ^ in.census[v](iu, iv)));
  }
  return BilinearCost(in.census[v], in.warps->width[v], in.warps->height[v], u, vv, ref);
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

// Scalar cost of planes [p0, p1) of pixel x in row y into out[0, p1 - p0) (row constants rc as
// above).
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
    out[p - p0] = PixelCost(c[0], c[1], c[2], c[3]);
  }
}

}  // namespace skysweep::depth::internal

namespace skysweep::depth::internal {

// Where pixel x of row y writes its costs: planes [first, first + count) from `out`
// (CostInput::bands, or every plane in the row-major full volume).
struct PixelPlanes {
  int first, count;
  std::uint8_t* out;
};
static inline PixelPlanes PixelPlanesOf(const CostInput& in, const PixelRect& rect, int x, int y,
                                        std::uint8_t* cost) {
  const std::ptrdiff_t i = static_cast<std::ptrdiff_t>(y - rect.y0) * rect.width() + (x - rect.x0);
  if (in.bands == nullptr) {
    const int P = in.warps->num_planes;
    return PixelPlanes{0, P, cost + i * P};
  }
  return PixelPlanes{in.bands->first[i], in.bands->count[i], cost + in.bands->start[i]};
}

}  // namespace skysweep::depth::internal
