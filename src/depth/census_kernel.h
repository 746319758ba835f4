// Row kernel of the optimized Census transform: builds clamped, border-extended copies of the
// seven source rows and shifts one comparison bit per window offset into bytes of all pixels of
// the row, then assembles the words (loops the compiler vectorises; compiled three times:
// baseline and inside the AVX2 / AVX-512 regions of census_avx2.cc / census_avx512.cc). Internal
// linkage and no std:: templates, so the AVX2 instantiation cannot leak into the baseline build
// (ODR).
#pragma once

#include <cstdint>

#include "stages.h"

namespace skysweep::depth::internal {

// Columns [x0, x1) of rows [y0, y1); neighbours outside the image are clamped into it, so a
// sub-rectangle gets exactly the descriptors of the whole-image transform.
// `dilation` (1 or 2) spaces the window's offsets (dx * dilation, dy * dilation).
static inline void CensusRows(ImageView<const std::uint8_t> gray, ImageView<std::uint64_t> out,
                              int y0, int y1, int x0, int x1, int dilation) {
  constexpr int kRy = kCensusHeight / 2;
  const int rx = kCensusWidth / 2 * dilation;  // half-width of the window in pixels
  const int w = x1 - x0, h = gray.height, last = gray.width - 1;
  // Extended rows: ext[r][i] = row(clamp(y + (r - kRy) * dilation))[clamp(x0 + i - rx)],
  // i in [0, w + 2 rx). Small buffer per call (rows are short); once per chunk, not per pixel.
  std::uint8_t* ext_mem = new std::uint8_t[kCensusHeight * (w + 2 * rx)];
  std::uint8_t* bytes = new std::uint8_t[8 * w];
  std::uint8_t* ext[kCensusHeight];
  for (int r = 0; r < kCensusHeight; ++r) ext[r] = ext_mem + r * (w + 2 * rx);
  for (int y = y0; y < y1; ++y) {
    for (int r = 0; r < kCensusHeight; ++r) {
      int yy = y + (r - kRy) * dilation;
      yy = yy < 0 ? 0 : (yy > h - 1 ? h - 1 : yy);
      const std::uint8_t* src = gray.Row(yy);
      // The columns inside the image as one copy, the clamped ones around it one by one.
      const int n = w + 2 * rx, first = x0 - rx;
      const int in0 = first < 0 ? -first : 0;
      const int in1 = first + n - 1 > last ? last - first + 1 : n;
      for (int i = 0; i < in0; ++i) ext[r][i] = src[0];
      if (in1 > in0) __builtin_memcpy(ext[r] + in0, src + first + in0, in1 - in0);
      for (int i = in1 > in0 ? in1 : in0; i < n; ++i) {
        const int xx = first + i;
        ext[r][i] = src[xx < 0 ? 0 : (xx > last ? last : xx)];
      }
    }
    // The 62 comparison bits in 8 bytes per pixel, 8 window offsets per byte (the first offset
    // of a group in the byte's top bit; the last group has 6), so the comparisons run on bytes
    // (32 / 64 pixels per vector) and only the final assembly on 64-bit words.
    const std::uint8_t* centre = ext[kRy] + rx;
    int offset = 0;  // window offset index in raster order, the centre skipped
    for (int r = 0; r < kCensusHeight; ++r) {
      for (int dx = 0; dx < kCensusWidth; ++dx) {
        if (r == kRy && dx == kCensusWidth / 2) continue;
        const std::uint8_t* nb = ext[r] + dx * dilation;
        std::uint8_t* byte = bytes + (offset / 8) * w;
        if (offset % 8 == 0) {
          for (int x = 0; x < w; ++x) byte[x] = static_cast<std::uint8_t>(nb[x] < centre[x]);
        } else {
          for (int x = 0; x < w; ++x)
            byte[x] = static_cast<std::uint8_t>((byte[x] << 1) | (nb[x] < centre[x] ? 1 : 0));
        }
        ++offset;
      }
    }
    // Offset i ends up in bit 61 - i: byte g (offsets 8g .. 8g + 7) at bits 61 - 8g .. 54 - 8g,
    // the last byte (offsets 56 .. 61) at bits 5 .. 0.
    std::uint64_t* dst = out.Row(y) + x0;
    for (int x = 0; x < w; ++x) {
      std::uint64_t v = 0;
      for (int g = 0; g < 7; ++g) v |= static_cast<std::uint64_t>(bytes[g * w + x]) << (54 - 8 * g);
      dst[x] = v | bytes[7 * w + x];
    }
  }
  delete[] bytes;
  delete[] ext_mem;
}

}  // namespace skysweep::depth::internal

// Defines the entry point `name` of a kernel file (census_avx2.cc, census_avx512.cc, declared in
// census.cc): CensusRows compiled for the target region the definition stands in. Use inside
// namespace skysweep::depth.
#define SKYSWEEP_DEFINE_CENSUS_ROWS(name)                                                     \
  void name(ImageView<const std::uint8_t> gray, ImageView<std::uint64_t> out, int y0, int y1, \
            int x0, int x1, int dilation) {                                                   \
    internal::CensusRows(gray, out, y0, y1, x0, x1, dilation);                                \
  }
