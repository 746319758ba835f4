// Winner-take-all over the aggregated plane costs with optional parabola sub-plane refinement
// and a cost-margin confidence (Ruf et al. 2018 use plain WTA; refinement is an optional addition).
#include <algorithm>

#include "skysweep/core/error.h"
#include "skysweep/core/parallel.h"
#include "stages.h"
#include "wta_kernel.h"

namespace skysweep::depth {

// Rows [y0, y1) of num_planes planes, or (bands != nullptr) of per-pixel bands (WtaBand), the
// index and `refinable` shifted by the band's first plane.
void WtaRowsAvx2(const std::uint16_t* sum, const PlaneBands* bands, int width, int num_planes,
                 const std::uint8_t* refinable, bool refine, ImageView<float> plane_index,
                 ImageView<float> confidence, int y0, int y1);

namespace {
// The plateau rule of stages.h over one pixel's D sums: first and last index of the minimum run,
// and the second-best cost S2.
void PlateauMinimum(const std::uint16_t* s, int D, int* first_out, int* last_out,
                    unsigned* s2_out) {
  int first = 0;
  for (int d = 1; d < D; ++d) {
    if (s[d] < s[first]) first = d;
  }
  int last = first;
  while (last + 1 < D && s[last + 1] == s[first]) ++last;
  unsigned s2 = 0xFFFFFFFFu;
  for (int d = 0; d < D; ++d) {
    if (d >= first - 1 && d <= last + 1) continue;
    if (s[d] < s2) s2 = s[d];
  }
  *first_out = first;
  *last_out = last;
  *s2_out = s2;
}

void WtaRowsScalar(const std::uint16_t* sum, const PlaneBands* bands, int width, int num_planes,
                   const std::uint8_t* refinable, bool refine, ImageView<float> plane_index,
                   ImageView<float> confidence, int y0, int y1) {
  const auto choose = [](const std::uint16_t* s, int D) {
    int first = 0, last = 0;
    unsigned s2 = 0;
    PlateauMinimum(s, D, &first, &last, &s2);
    const int best = first + (last - first) / 2;
    if (s2 == 0xFFFFFFFFu) s2 = s[best];
    return internal::WtaChoice{best, s[best], s2};
  };
  internal::WtaRowsWith(sum, bands, width, num_planes, refinable, refine, plane_index, confidence,
                        y0, y1, choose);
}

void CheckWtaOutputs(int width, int height, ImageView<float> plane_index,
                     ImageView<float> confidence) {
  SKYSWEEP_CHECK(plane_index.width == width && plane_index.height == height &&
                 confidence.width == width && confidence.height == height)
      << "wta output size";
}

void WtaRows(const std::uint16_t* sum, const PlaneBands* bands, int width, int height,
             int num_planes, const std::uint8_t* refinable, bool refine,
             ImageView<float> plane_index, ImageView<float> confidence, int num_threads) {
  const auto simd_size = [](int n) { return n % 16 == 0 && n >= 16; };
  const bool simd =
      SimdLevel() >= 1 &&
      (bands != nullptr ? std::all_of(bands->count.begin(), bands->count.end(), simd_size)
                        : simd_size(num_planes));
  ParallelFor(0, height, 8, num_threads, [&](int y0, int y1) {
    if (simd) {
      WtaRowsAvx2(sum, bands, width, num_planes, refinable, refine, plane_index, confidence, y0,
                  y1);
    } else {
      WtaRowsScalar(sum, bands, width, num_planes, refinable, refine, plane_index, confidence, y0,
                    y1);
    }
  });
}

}  // namespace

void WtaBandReference(const std::uint16_t* sum, const PlaneBands& bands, int width, int height,
                      const std::uint8_t* refinable, bool refine, ImageView<float> plane_index,
                      ImageView<float> confidence) {
  CheckWtaOutputs(width, height, plane_index, confidence);
  WtaRowsScalar(sum, &bands, width, 0, refinable, refine, plane_index, confidence, 0, height);
}

void WtaBand(const std::uint16_t* sum, const PlaneBands& bands, int width, int height,
             const std::uint8_t* refinable, bool refine, ImageView<float> plane_index,
             ImageView<float> confidence, int num_threads) {
  CheckWtaOutputs(width, height, plane_index, confidence);
  WtaRows(sum, &bands, width, height, 0, refinable, refine, plane_index, confidence, num_threads);
}

void WtaReference(const std::uint16_t* sum, int width, int height, int num_planes,
                  const std::uint8_t* refinable, bool refine, ImageView<float> plane_index,
                  ImageView<float> confidence) {
  CheckWtaOutputs(width, height, plane_index, confidence);
  WtaRowsScalar(sum, nullptr, width, num_planes, refinable, refine, plane_index, confidence, 0,
                height);
}

void Wta(const std::uint16_t* sum, int width, int height, int num_planes,
         const std::uint8_t* refinable, bool refine, ImageView<float> plane_index,
         ImageView<float> confidence, int num_threads) {
  CheckWtaOutputs(width, height, plane_index, confidence);
  WtaRows(sum, nullptr, width, height, num_planes, refinable, refine, plane_index, confidence,
          num_threads);
}

}  // namespace skysweep::depth
