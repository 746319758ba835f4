// 3x3 median of a depth map over the valid pixels of each window (the paper's post-filter; it
// filters the fused map, so the median does not erode RoI borders with the invalid outside).
#include <algorithm>
#include <cmath>
#include <vector>

#include "skysweep/core/error.h"
#include "skysweep/core/parallel.h"
#include "stages.h"

namespace skysweep::depth {
void MedianRowsAvx2(ImageView<const float> in, ImageView<float> out, int y0, int y1);

namespace {
inline bool Valid(float v) { return v > 0.0f && std::isfinite(v); }
}  // namespace

// Scalar rows [y0, y1), columns [x0, x1) (also the AVX2 kernel's fallback).
void MedianRowsScalar(ImageView<const float> in, ImageView<float> out, int y0, int y1, int x0,
                      int x1) {
  const int w = in.width, h = in.height;
  for (int y = y0; y < y1; ++y) {
    for (int x = x0; x < x1; ++x) {
      const float c = in(x, y);
      if (!Valid(c)) {
        out(x, y) = 0.0f;
        continue;
      }
      float v[9];
      int n = 0;
      for (int yy = std::max(0, y - 1); yy <= std::min(h - 1, y + 1); ++yy) {
        const float* row = in.Row(yy);
        for (int xx = std::max(0, x - 1); xx <= std::min(w - 1, x + 1); ++xx) {
          const float a = row[xx];
          if (!Valid(a)) continue;
          // Insertion keeps v[0..n) sorted (at most 9 elements).
          int k = n++;
          while (k > 0 && v[k - 1] > a) {
            v[k] = v[k - 1];
            --k;
          }
          v[k] = a;
        }
      }
      out(x, y) = v[(n - 1) / 2];
    }
  }
}

void Median3x3Reference(ImageView<const float> in, ImageView<float> out) {
  SKYSWEEP_CHECK(in.width == out.width && in.height == out.height) << "median sizes";
  SKYSWEEP_CHECK(in.data != out.data) << "median cannot run in place";
  const int w = in.width, h = in.height;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      if (!Valid(in(x, y))) {
        out(x, y) = 0.0f;
        continue;
      }
      std::vector<float> v;
      for (int yy = y - 1; yy <= y + 1; ++yy) {
        for (int xx = x - 1; xx <= x + 1; ++xx) {
          if (xx < 0 || yy < 0 || xx >= w || yy >= h) continue;
          if (Valid(in(xx, yy))) v.push_back(in(xx, yy));
        }
      }
      std::sort(v.begin(), v.end());
      out(x, y) = v[(v.size() - 1) / 2];
    }
  }
}

void Median3x3(ImageView<const float> in, ImageView<float> out, int num_threads) {
  SKYSWEEP_CHECK(in.width == out.width && in.height == out.height) << "median sizes";
  SKYSWEEP_CHECK(in.data != out.data) << "median cannot run in place";
  const bool avx2 = SimdLevel() >= 1;
  ParallelFor(0, in.height, 32, num_threads, [&](int y0, int y1) {
    if (avx2) {
      MedianRowsAvx2(in, out, y0, y1);
    } else {
      MedianRowsScalar(in, out, y0, y1, 0, in.width);
    }
  });
}

}  // namespace skysweep::depth
