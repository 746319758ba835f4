// AVX2 3x3 median rows: windows whose nine values are all valid use the 19-exchange median
// network (Paeth / Devillard opt_med9) on 8 pixels at once; other pixels take the scalar path.
// Selection is exact, so the result equals Median3x3Reference bit for bit.

#include "simd_target.h"
#include "stages.h"

// Everything below is compiled for AVX2 only (simd_target.h); the headers above stay baseline.
SKYSWEEP_TARGET_AVX2_BEGIN

namespace skysweep::depth {

void MedianRowsScalar(ImageView<const float> in, ImageView<float> out, int y0, int y1, int x0,
                      int x1);

namespace {
inline void Sort2(__m256& a, __m256& b) {
  const __m256 lo = _mm256_min_ps(a, b);
  b = _mm256_max_ps(a, b);
  a = lo;
}
}  // namespace

void MedianRowsAvx2(ImageView<const float> in, ImageView<float> out, int y0, int y1) {
  const int w = in.width, h = in.height;
  const __m256 zero = _mm256_setzero_ps();
  const __m256 inf = _mm256_set1_ps(__builtin_inff());
  for (int y = y0; y < y1; ++y) {
    if (y == 0 || y == h - 1 || w < 10) {
      MedianRowsScalar(in, out, y, y + 1, 0, w);
      continue;
    }
    const float* r0 = in.Row(y - 1);
    const float* r1 = in.Row(y);
    const float* r2 = in.Row(y + 1);
    float* o = out.Row(y);
    MedianRowsScalar(in, out, y, y + 1, 0, 1);
    int x = 1;
    for (; x + 8 <= w - 1; x += 8) {
      __m256 p[9] = {
          _mm256_loadu_ps(r0 + x - 1), _mm256_loadu_ps(r0 + x), _mm256_loadu_ps(r0 + x + 1),
          _mm256_loadu_ps(r1 + x - 1), _mm256_loadu_ps(r1 + x), _mm256_loadu_ps(r1 + x + 1),
          _mm256_loadu_ps(r2 + x - 1), _mm256_loadu_ps(r2 + x), _mm256_loadu_ps(r2 + x + 1)};
      // Eight invalid centres (outside the RoIs of a selective map): eight invalid outputs.
      const __m256 centre = _mm256_and_ps(_mm256_cmp_ps(p[4], zero, _CMP_GT_OQ),
                                          _mm256_cmp_ps(p[4], inf, _CMP_LT_OQ));
      if (_mm256_movemask_ps(centre) == 0) {
        _mm256_storeu_ps(o + x, zero);
        continue;
      }
      __m256 valid = _mm256_and_ps(_mm256_cmp_ps(p[0], zero, _CMP_GT_OQ),
                                   _mm256_cmp_ps(p[0], inf, _CMP_LT_OQ));
      for (int k = 1; k < 9; ++k) {
        valid = _mm256_and_ps(valid, _mm256_and_ps(_mm256_cmp_ps(p[k], zero, _CMP_GT_OQ),
                                                   _mm256_cmp_ps(p[k], inf, _CMP_LT_OQ)));
      }
      if (_mm256_movemask_ps(valid) != 0xFF) {
        MedianRowsScalar(in, out, y, y + 1, x, x + 8);
        continue;
      }
      Sort2(p[1], p[2]);
      Sort2(p[4], p[5]);
      Sort2(p[7], p[8]);
      Sort2(p[0], p[1]);
      Sort2(p[3], p[4]);
      Sort2(p[6], p[7]);
      Sort2(p[1], p[2]);
      Sort2(p[4], p[5]);
      Sort2(p[7], p[8]);
      Sort2(p[0], p[3]);
      Sort2(p[5], p[8]);
      Sort2(p[4], p[7]);
      Sort2(p[3], p[6]);
      Sort2(p[1], p[4]);
      Sort2(p[2], p[5]);
      Sort2(p[4], p[7]);
      Sort2(p[4], p[2]);
      Sort2(p[6], p[4]);
      Sort2(p[4], p[2]);
      _mm256_storeu_ps(o + x, p[4]);
    }
    MedianRowsScalar(in, out, y, y + 1, x, w);
  }
}

}  // namespace skysweep::depth

SKYSWEEP_TARGET_END
