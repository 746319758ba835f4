// Runtime CPU dispatch for the depth kernels (OpenCV-style: baseline build, SIMD files compiled
// in target regions (simd_target.h), the level chosen once from cpuid). The environment variable
// SKYSWEEP_SIMD=scalar|avx2|avx512 caps the level (as OPENCV_CPU_DISABLE does), e.g. to compare
// the kernels of one machine.
#include <algorithm>
#include <atomic>
#include <cstdlib>
#include <cstring>

#include "stages.h"

namespace skysweep::depth {
namespace {

int DetectedSimdLevel() {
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

int CapFromEnvironment() {
  const char* v = std::getenv("SKYSWEEP_SIMD");
  if (v == nullptr) return 2;
  if (std::strcmp(v, "scalar") == 0) return 0;
  if (std::strcmp(v, "avx2") == 0) return 1;
  return 2;  // "avx512", empty or unknown: no cap
}

std::atomic<int>& Cap() {
  static std::atomic<int> cap{CapFromEnvironment()};
  return cap;
}

}  // namespace

int SimdLevel() { return std::min(DetectedSimdLevel(), Cap().load(std::memory_order_relaxed)); }

int SetSimdLevelCap(int level) { return Cap().exchange(level); }

}  // namespace skysweep::depth
