// 9x7 Census transform (Zabih & Woodfill 1994) as used by the paper's matching cost (Ruf et al.
// 2018, Sec. 3.2): 62 comparison bits per pixel, neighbour < centre. Border pixels use clamped
// (replicated) neighbours; the paper does not specify its border rule.
#include <algorithm>

#include "census_kernel.h"
#include "skysweep/core/error.h"
#include "skysweep/core/parallel.h"
#include "stages.h"

namespace skysweep::depth {

void CensusRowsAvx2(ImageView<const std::uint8_t> gray, ImageView<std::uint64_t> out, int y0,
                    int y1, int x0, int x1, int dilation);
void CensusRowsAvx512(ImageView<const std::uint8_t> gray, ImageView<std::uint64_t> out, int y0,
                      int y1, int x0, int x1, int dilation);

namespace {
void CheckCensusArgs(ImageView<const std::uint8_t> gray, ImageView<std::uint64_t> out,
                     const PixelRect& rect) {
  SKYSWEEP_CHECK(gray.channels == 1 && out.width == gray.width && out.height == gray.height)
      << "census sizes";
  SKYSWEEP_CHECK(rect.x0 >= 0 && rect.y0 >= 0 && rect.x1 <= gray.width && rect.y1 <= gray.height)
      << "census rect outside the image";
}
}  // namespace

void CensusReference(ImageView<const std::uint8_t> gray, ImageView<std::uint64_t> out) {
  CensusReference(gray, out, PixelRect{0, 0, gray.width, gray.height}, 1);
}

void CensusReference(ImageView<const std::uint8_t> gray, ImageView<std::uint64_t> out,
                     const PixelRect& rect, int dilation) {
  CheckCensusArgs(gray, out, rect);
  SKYSWEEP_CHECK(dilation == 1 || dilation == 2) << "census dilation " << dilation;
  const int w = gray.width, h = gray.height;
  for (int y = rect.y0; y < rect.y1; ++y) {
    for (int x = rect.x0; x < rect.x1; ++x) {
      const std::uint8_t c = gray(x, y);
      std::uint64_t bits = 0;
      for (int dy = -kCensusHeight / 2; dy <= kCensusHeight / 2; ++dy) {
        for (int dx = -kCensusWidth / 2; dx <= kCensusWidth / 2; ++dx) {
          if (dx == 0 && dy == 0) continue;
          const int xx = std::clamp(x + dx * dilation, 0, w - 1);
          const int yy = std::clamp(y + dy * dilation, 0, h - 1);
          bits = (bits << 1) | (gray(xx, yy) < c ? 1u : 0u);
        }
      }
      out(x, y) = bits;
    }
  }
}

void Census(ImageView<const std::uint8_t> gray, ImageView<std::uint64_t> out, int num_threads) {
  Census(gray, out, PixelRect{0, 0, gray.width, gray.height}, num_threads, 1);
}

void Census(ImageView<const std::uint8_t> gray, ImageView<std::uint64_t> out, const PixelRect& rect,
            int num_threads, int dilation) {
  CheckCensusArgs(gray, out, rect);
  SKYSWEEP_CHECK(dilation == 1 || dilation == 2) << "census dilation " << dilation;
  if (rect.empty()) return;
  const int level = SimdLevel();
  ParallelFor(rect.y0, rect.y1, 16, num_threads, [&](int y0, int y1) {
    if (level >= 2) {
      CensusRowsAvx512(gray, out, y0, y1, rect.x0, rect.x1, dilation);
    } else if (level >= 1) {
      CensusRowsAvx2(gray, out, y0, y1, rect.x0, rect.x1, dilation);
    } else {
      internal::CensusRows(gray, out, y0, y1, rect.x0, rect.x1, dilation);
    }
  });
}

}  // namespace skysweep::depth
