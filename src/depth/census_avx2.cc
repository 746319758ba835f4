// The Census row kernel compiled for AVX2 (see census_kernel.h); selected at run time.

#include "simd_target.h"
#include "stages.h"
// Everything below is compiled for AVX2 only (simd_target.h); the headers above stay baseline.
SKYSWEEP_TARGET_AVX2_BEGIN
#include "census_kernel.h"

namespace skysweep::depth {

SKYSWEEP_DEFINE_CENSUS_ROWS(CensusRowsAvx2)

}  // namespace skysweep::depth

SKYSWEEP_TARGET_END
