// The Census row kernel compiled with -mavx2 (see census_kernel.h); selected at run time.
#include "depth/census_kernel.h"

namespace skysweep::depth {

void CensusRowsAvx2(ImageView<const std::uint8_t> gray, ImageView<std::uint64_t> out, int y0,
                    int y1) {
  internal::CensusRows(gray, out, y0, y1);
}

}  // namespace skysweep::depth
