// Winner-take-all over the aggregated plane costs with optional parabola sub-plane refinement
// and a cost-margin confidence (Ruf et al. 2018 use plain WTA; refinement is an optional addition).
#include "depth/stages.h"
#include "depth/wta_kernel.h"
#include "skysweep/core/error.h"
#include "skysweep/core/parallel.h"

namespace skysweep::depth {

void WtaRowsAvx2(const std::uint16_t* sum, int width, int num_planes, const std::uint8_t* refinable,
                 bool refine, ImageView<float> plane_index, ImageView<float> confidence, int y0,
                 int y1);

namespace {
void WtaRowsScalar(const std::uint16_t* sum, int width, int num_planes,
                   const std::uint8_t* refinable, bool refine, ImageView<float> plane_index,
                   ImageView<float> confidence, int y0, int y1) {
  const int D = num_planes;
  for (int y = y0; y < y1; ++y) {
    for (int x = 0; x < width; ++x) {
      const std::uint16_t* s = sum + (static_cast<std::size_t>(y) * width + x) * D;
      int first = 0;
      for (int d = 1; d < D; ++d) {
        if (s[d] < s[first]) first = d;
      }
      int last = first;
      while (last + 1 < D && s[last + 1] == s[first]) ++last;
      const int best = first + (last - first) / 2;
      unsigned s2 = 0xFFFFFFFFu;
      for (int d = 0; d < D; ++d) {
        if (d >= first - 1 && d <= last + 1) continue;
        if (s[d] < s2) s2 = s[d];
      }
      if (s2 == 0xFFFFFFFFu) s2 = s[best];
      internal::WtaFinish(s, D, best, s[best], s2, refinable, refine, &plane_index(x, y),
                          &confidence(x, y));
    }
  }
}
}  // namespace

void WtaReference(const std::uint16_t* sum, int width, int height, int num_planes,
                  const std::uint8_t* refinable, bool refine, ImageView<float> plane_index,
                  ImageView<float> confidence) {
  SKYSWEEP_CHECK(plane_index.width == width && plane_index.height == height &&
                 confidence.width == width && confidence.height == height)
      << "wta output size";
  WtaRowsScalar(sum, width, num_planes, refinable, refine, plane_index, confidence, 0, height);
}

void Wta(const std::uint16_t* sum, int width, int height, int num_planes,
         const std::uint8_t* refinable, bool refine, ImageView<float> plane_index,
         ImageView<float> confidence, int num_threads) {
  SKYSWEEP_CHECK(plane_index.width == width && plane_index.height == height &&
                 confidence.width == width && confidence.height == height)
      << "wta output size";
  const bool simd = SimdLevel() >= 1 && num_planes % 16 == 0 && num_planes >= 16;
  ParallelFor(0, height, 8, num_threads, [&](int y0, int y1) {
    if (simd) {
      WtaRowsAvx2(sum, width, num_planes, refinable, refine, plane_index, confidence, y0, y1);
    } else {
      WtaRowsScalar(sum, width, num_planes, refinable, refine, plane_index, confidence, y0, y1);
    }
  });
}

}  // namespace skysweep::depth
