// The Census row kernel compiled for AVX-512 (see census_kernel.h); selected at run time.

#include "depth/simd_target.h"
#include "depth/stages.h"
// Everything below is compiled for AVX-512 only (simd_target.h); the headers above stay baseline.
SKYSWEEP_TARGET_AVX512_BEGIN
#include "depth/census_kernel.h"

namespace skysweep::depth {

void CensusRowsAvx512(ImageView<const std::uint8_t> gray, ImageView<std::uint64_t> out, int y0,
                      int y1, int x0, int x1, int dilation) {
  internal::CensusRows(gray, out, y0, y1, x0, x1, dilation);
}

}  // namespace skysweep::depth

SKYSWEEP_TARGET_END
