// AVX2 SGM kernel: the group kernel of sgm_group_kernel.h (one group of four paths over a range of
// rows of its sweep) with 16 planes per vector. Bit-identical to SgmReference.

#include <cstddef>
#include <cstdint>
#include <utility>

#include "simd_target.h"
#include "stages.h"

// Everything below is compiled for AVX2 only (simd_target.h); the headers above stay baseline.
SKYSWEEP_TARGET_AVX2_BEGIN
#include "sgm_avx2_step.h"
#include "sgm_group_kernel.h"

namespace skysweep::depth {
namespace {
// 16 planes per vector, the Lanes of SgmGroupKernel.
struct Avx2Lanes {
  using Vec = __m256i;
  static constexpr int kPlanes = 16;
  static Vec Broadcast(int v) { return _mm256_set1_epi16(static_cast<short>(v)); }
  static Vec LoadCosts(const std::uint8_t* c) {
    return _mm256_cvtepu8_epi16(_mm_loadu_si128(reinterpret_cast<const __m128i*>(c)));
  }
  static Vec Load(const std::uint16_t* p) {
    return _mm256_loadu_si256(reinterpret_cast<const __m256i*>(p));
  }
  static void Store(std::uint16_t* p, Vec v) {
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(p), v);
  }
  static Vec Zero() { return _mm256_setzero_si256(); }
  static Vec Min(Vec a, Vec b) { return _mm256_min_epu16(a, b); }
  static Vec Add(Vec a, Vec b) { return _mm256_add_epi16(a, b); }
  static Vec Step(const std::uint16_t* prev, Vec cost, Vec p1, Vec min_prev, Vec min_prev_p2) {
    return internal::PathStep16(prev, cost, p1, min_prev, min_prev_p2);
  }
  static std::uint16_t HorizontalMin(Vec v) { return internal::HorizontalMin16(v); }
};
}  // namespace

std::size_t SgmGroupBufferElements(int width, int num_planes) {
  return internal::SgmGroupRows::Elements(width, internal::SgmSlotSize(num_planes));
}

void SgmGroupAvx2(const std::uint8_t* cost, int width, int height, int num_planes,
                  const std::uint8_t* line_mask, const SgmParams& params, int sign, int row_begin,
                  int row_end, bool accumulate, std::uint16_t* sum, std::uint16_t* buffer) {
  internal::SgmGroupKernel<Avx2Lanes>(cost, width, height, num_planes, line_mask, params, sign,
                                      row_begin, row_end, accumulate, sum, buffer);
}

}  // namespace skysweep::depth

SKYSWEEP_TARGET_END
