// 9x7 Census transform (Zabih & Woodfill 1994) as used by the paper's matching cost (Ruf et al.
// 2018, Sec. 3.2): 62 comparison bits per pixel, neighbour < centre. Border pixels use clamped
// (replicated) neighbours; the paper does not specify its border rule.
#include <algorithm>

#include "depth/census_kernel.h"
#include "depth/stages.h"
#include "skysweep/core/error.h"
#include "skysweep/core/parallel.h"

namespace skysweep::depth {

void CensusRowsAvx2(ImageView<const std::uint8_t> gray, ImageView<std::uint64_t> out, int y0,
                    int y1);

void CensusReference(ImageView<const std::uint8_t> gray, ImageView<std::uint64_t> out) {
  SKYSWEEP_CHECK(gray.channels == 1 && out.width == gray.width && out.height == gray.height)
      << "census sizes";
  const int w = gray.width, h = gray.height;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const std::uint8_t c = gray(x, y);
      std::uint64_t bits = 0;
      for (int dy = -kCensusHeight / 2; dy <= kCensusHeight / 2; ++dy) {
        for (int dx = -kCensusWidth / 2; dx <= kCensusWidth / 2; ++dx) {
          if (dx == 0 && dy == 0) continue;
          const int xx = std::clamp(x + dx, 0, w - 1);
          const int yy = std::clamp(y + dy, 0, h - 1);
          bits = (bits << 1) | (gray(xx, yy) < c ? 1u : 0u);
        }
      }
      out(x, y) = bits;
    }
  }
}

void Census(ImageView<const std::uint8_t> gray, ImageView<std::uint64_t> out, int num_threads) {
  SKYSWEEP_CHECK(gray.channels == 1 && out.width == gray.width && out.height == gray.height)
      << "census sizes";
  const bool avx2 = SimdLevel() >= 1;
  ParallelFor(0, gray.height, 16, num_threads, [&](int y0, int y1) {
    if (avx2) {
      CensusRowsAvx2(gray, out, y0, y1);
    } else {
      internal::CensusRows(gray, out, y0, y1);
    }
  });
}

}  // namespace skysweep::depth
