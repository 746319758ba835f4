// Runtime CPU dispatch for the depth kernels (OpenCV-style: baseline build, SIMD files compiled
// in target regions (simd_target.h), the level chosen once from cpuid).
#include "depth/stages.h"

namespace skysweep::depth {

int SimdLevel() {
  static const int level = [] {
    __builtin_cpu_init();
    if (__builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw") &&
        __builtin_cpu_supports("avx512vl") && __builtin_cpu_supports("avx512vpopcntdq") &&
        __builtin_cpu_supports("avx2")) {
      return 2;
    }
    if (__builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma") &&
        __builtin_cpu_supports("popcnt")) {
      return 1;
    }
    return 0;
  }();
  return level;
}

}  // namespace skysweep::depth
