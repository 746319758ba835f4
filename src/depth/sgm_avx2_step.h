// The AVX2 recursion step shared by the SGM kernels (sgm_avx2.cc, sgm_band_avx2.cc): 16 planes of
// one path, L = C + min(Lp(d), Lp(d -+ 1) + P1, min Lp + P2) - min Lp with saturated neighbour
// terms (0xFFFF = infinite stays infinite). Internal linkage; include inside an AVX2 region only.
#pragma once

#include <immintrin.h>

#include <cstdint>

namespace skysweep::depth::internal {
namespace {

// prev: the predecessor's path costs at the 16 planes (prev[-1] and prev[16] readable);
// cost: the 16 costs widened to uint16; min_prev / min_prev_p2: min Lp and min Lp + P2 broadcast.
inline __m256i PathStep16(const std::uint16_t* prev, __m256i cost, __m256i p1, __m256i min_prev,
                          __m256i min_prev_p2) {
  const __m256i a = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(prev));
  const __m256i am = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(prev - 1));
  const __m256i ap = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(prev + 1));
  __m256i t = _mm256_min_epu16(_mm256_adds_epu16(am, p1), _mm256_adds_epu16(ap, p1));
  t = _mm256_min_epu16(t, a);
  t = _mm256_min_epu16(t, min_prev_p2);
  return _mm256_sub_epi16(_mm256_add_epi16(cost, t), min_prev);
}

inline std::uint16_t HorizontalMin16(__m256i v) {
  const __m128i m = _mm_min_epu16(_mm256_castsi256_si128(v), _mm256_extracti128_si256(v, 1));
  return static_cast<std::uint16_t>(_mm_cvtsi128_si32(_mm_minpos_epu16(m)) & 0xFFFF);
}

}  // namespace
}  // namespace skysweep::depth::internal
