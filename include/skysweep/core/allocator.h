// Process-wide allocator policy. glibc's default malloc returns every freed block above its
// (dynamic) mmap threshold to the kernel and trims the heap top at 128 kB, so a detector or depth
// call that allocates and frees tens of MB per call pays ~20 000 page faults each time. The
// program, the Python module and the benchmarks call TuneAllocator() once at start-up:
//   M_MMAP_THRESHOLD 32 MiB (glibc's maximum): blocks below it come from the heap and are reused;
//   M_TRIM_THRESHOLD 1 GiB: freed heap memory is kept for the next call, not trimmed;
//   M_TOP_PAD 256 MiB: the heap grows in large steps (address space only; pages are touched on
//   use). OpenCV's StereoSGBM MODE_HH (the depth benchmarks' peer) needs this one: with a 64 MiB
//   pad it still faults its per-call buffers in, ~3.8x its time at 960x540, 128 disparities.
// Resident memory therefore stays at its peak instead of falling between calls. Opt out with the
// environment variable SKYSWEEP_MALLOC=system, or by setting glibc.malloc.* in GLIBC_TUNABLES (a
// user's own tunables are left as they are).
#pragma once

#include <string>

namespace skysweep {

struct AllocatorPolicy {
  bool tuned = false;  // the thresholds above were applied
  std::string reason;  // why not, when not ("SKYSWEEP_MALLOC=system", "GLIBC_TUNABLES", ...)
};

// Applies the policy once per process (later calls return the first result). Thread-safe.
AllocatorPolicy TuneAllocator();

}  // namespace skysweep
