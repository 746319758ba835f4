// AVX-512 (BW) SGM kernel: the group kernel of sgm_group_kernel.h with 32 planes per vector;
// requires num_planes % 32 == 0. Bit-identical to SgmReference.
// GCC 12 false positive inside avx512fintrin.h (_mm512_undefined_* behind the casts).
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

#include <cstddef>
#include <cstdint>
#include <utility>

#include "simd_target.h"
#include "stages.h"

// Everything below is compiled for AVX-512 only (simd_target.h); the headers above stay baseline.
SKYSWEEP_TARGET_AVX512_BEGIN
#include "sgm_group_kernel.h"

namespace skysweep::depth {
namespace {
// 32 planes per vector, the Lanes of SgmGroupKernel.
struct Avx512Lanes {
  using Vec = __m512i;
  static constexpr int kPlanes = 32;
  static Vec Broadcast(int v) { return _mm512_set1_epi16(static_cast<short>(v)); }
  static Vec LoadCosts(const std::uint8_t* c) {
    return _mm512_cvtepu8_epi16(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(c)));
  }
  static Vec Load(const std::uint16_t* p) { return _mm512_loadu_si512(p); }
  static void Store(std::uint16_t* p, Vec v) { _mm512_storeu_si512(p, v); }
  static Vec Zero() { return _mm512_setzero_si512(); }
  static Vec Min(Vec a, Vec b) { return _mm512_min_epu16(a, b); }
  static Vec Add(Vec a, Vec b) { return _mm512_add_epi16(a, b); }
  // L = C + min(Lp(d), Lp(d -+ 1) + P1, min Lp + P2) - min Lp, as PathStep16 (sgm_avx2_step.h).
  static Vec Step(const std::uint16_t* prev, Vec cost, Vec p1, Vec min_prev, Vec min_prev_p2) {
    const __m512i a = _mm512_loadu_si512(prev);
    const __m512i am = _mm512_loadu_si512(prev - 1);
    const __m512i ap = _mm512_loadu_si512(prev + 1);
    __m512i t = _mm512_min_epu16(_mm512_adds_epu16(am, p1), _mm512_adds_epu16(ap, p1));
    t = _mm512_min_epu16(t, a);
    t = _mm512_min_epu16(t, min_prev_p2);
    return _mm512_sub_epi16(_mm512_add_epi16(cost, t), min_prev);
  }
  static std::uint16_t HorizontalMin(Vec v512) {
    const __m256i v =
        _mm256_min_epu16(_mm512_castsi512_si256(v512), _mm512_extracti64x4_epi64(v512, 1));
    const __m128i m = _mm_min_epu16(_mm256_castsi256_si128(v), _mm256_extracti128_si256(v, 1));
    return static_cast<std::uint16_t>(_mm_cvtsi128_si32(_mm_minpos_epu16(m)) & 0xFFFF);
  }
};
}  // namespace

void SgmGroupAvx512(const std::uint8_t* cost, int width, int height, int num_planes,
                    const std::uint8_t* line_mask, const SgmParams& params, int sign, int row_begin,
                    int row_end, bool accumulate, std::uint16_t* sum, std::uint16_t* buffer) {
  internal::SgmGroupKernel<Avx512Lanes>(cost, width, height, num_planes, line_mask, params, sign,
                                        row_begin, row_end, accumulate, sum, buffer);
}

}  // namespace skysweep::depth

SKYSWEEP_TARGET_END
