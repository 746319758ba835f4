// Instruction-set regions for the SIMD kernel files (cost_avx2.cc, sgm_avx512.cc, ...).
//
// Why not per-file -mavx2 / -mavx512f: every inline function or template that such a file
// instantiates out of line from a common header (std::vector, std::fill, ImageView) becomes a
// COMDAT compiled with AVX instructions, and the linker may keep that copy for the whole binary:
// code outside the dispatched kernels would then crash on a CPU without AVX2 (an ODR hazard).
// Instead a kernel file includes every header with external-linkage code first (baseline target),
// then opens a region; only the functions defined inside it (the kernels and the file's own
// static helpers, including the internal-linkage kernel headers) get the instruction set.
// Template instantiations keep the target of their definition, i.e. baseline.
// `simd_odr_check` (CMakeLists.txt) disassembles the COMDATs of these objects and fails on any
// VEX/EVEX instruction.
//
//   #include <vector>
//   #include "stages.h"
//   SKYSWEEP_TARGET_AVX2_BEGIN
//   #include "cost_kernel.h"   // static inline helpers: compiled for AVX2 here
//   ... kernels ...
//   SKYSWEEP_TARGET_END
#pragma once

#include <immintrin.h>  // intrinsics carry their own target attributes: usable inside the region

// _Pragma takes one string literal, which clang-format would split:
// clang-format off
#if defined(__clang__)
#define SKYSWEEP_TARGET_AVX2_BEGIN \
  _Pragma("clang attribute push(__attribute__((target(\"avx2,fma,popcnt\"))), apply_to = function)")
#define SKYSWEEP_TARGET_AVX512_BEGIN                                                                   \
  _Pragma("clang attribute push(__attribute__((target(\"avx512f,avx512bw,avx512vl,avx512vpopcntdq,avx2,fma,popcnt\"))), apply_to = function)")
#define SKYSWEEP_TARGET_END _Pragma("clang attribute pop")
#else
#define SKYSWEEP_TARGET_AVX2_BEGIN _Pragma("GCC push_options") _Pragma("GCC target(\"avx2,fma,popcnt\")")
#define SKYSWEEP_TARGET_AVX512_BEGIN \
  _Pragma("GCC push_options")        \
      _Pragma("GCC target(\"avx512f,avx512bw,avx512vl,avx512vpopcntdq,avx2,fma,popcnt\")")
#define SKYSWEEP_TARGET_END _Pragma("GCC pop_options")
#endif
// clang-format on
