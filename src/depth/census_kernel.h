// Row kernel of the optimized Census transform: builds clamped, border-extended copies of the
// seven source rows and shifts one comparison bit per window offset into all pixels of the row
// (a loop the compiler vectorises; compiled twice: baseline and inside the AVX2 region of
// census_avx2.cc). Internal linkage
// and no std:: templates, so the AVX2 instantiation cannot leak into the baseline build (ODR).
#pragma once

#include <cstdint>

#include "depth/stages.h"

namespace skysweep::depth::internal {

static inline void CensusRows(ImageView<const std::uint8_t> gray, ImageView<std::uint64_t> out, int y0,
                       int y1) {
  constexpr int kRx = kCensusWidth / 2, kRy = kCensusHeight / 2;
  const int w = gray.width, h = gray.height;
  // Extended rows: ext[r][i] = row(clamp(y + r - kRy))[clamp(i - kRx)], i in [0, w + 2 kRx).
  // Small fixed buffer per call (rows are short); allocated once per chunk, not per pixel.
  std::uint8_t* ext_mem = new std::uint8_t[kCensusHeight * (w + 2 * kRx)];
  std::uint8_t* ext[kCensusHeight];
  for (int r = 0; r < kCensusHeight; ++r) ext[r] = ext_mem + r * (w + 2 * kRx);
  for (int y = y0; y < y1; ++y) {
    for (int r = 0; r < kCensusHeight; ++r) {
      int yy = y + r - kRy;
      yy = yy < 0 ? 0 : (yy > h - 1 ? h - 1 : yy);
      const std::uint8_t* src = gray.Row(yy);
      for (int i = 0; i < kRx; ++i) {
        ext[r][i] = src[0];
        ext[r][w + kRx + i] = src[w - 1];
      }
      for (int i = 0; i < w; ++i) ext[r][kRx + i] = src[i];
    }
    std::uint64_t* dst = out.Row(y);
    const std::uint8_t* centre = ext[kRy] + kRx;
    for (int x = 0; x < w; ++x) dst[x] = 0;
    for (int r = 0; r < kCensusHeight; ++r) {
      for (int dx = 0; dx < kCensusWidth; ++dx) {
        if (r == kRy && dx == kRx) continue;
        const std::uint8_t* nb = ext[r] + dx;
        for (int x = 0; x < w; ++x) {
          dst[x] = (dst[x] << 1) | static_cast<std::uint64_t>(nb[x] < centre[x]);
        }
      }
    }
  }
  delete[] ext_mem;
}

}  // namespace skysweep::depth::internal
