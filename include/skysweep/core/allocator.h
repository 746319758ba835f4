// Process-wide allocator policy. glibc's default malloc returns every freed block above its
// (dynamic) mmap threshold to the kernel and trims the heap top at 128 kB, so a detector or depth
// call that allocates and frees tens of MB per call pays ~20 000 page faults each time. The
// program, the Python module and the benchmarks call TuneAllocator() once at start-up:
//   M_MMAP_THRESHOLD 32 MiB (glibc's maximum): blocks below it come from the heap and are reused;
//   M_TRIM_THRESHOLD 1 GiB: freed heap memory is kept for the next call, not trimmed;
//   M_TOP_PAD 256 MiB: the heap grows in large steps (address space only; pages are touched on
//   use). OpenCV's StereoSGBM MODE_HH (the depth benchmarks' peer) needs this one: with a 64 MiB
//   pad it still faults its per-call buffers in, ~3.8x its time at 960x540, 128 disparities.
//   M_ARENA_MAX 1 (unless MALLOC_ARENA_MAX is set): every thread allocates from the main heap,
//   so the next point covers the worker threads too (the depth engine's LSD thread allocates
//   ~20 MB per call inside OpenCV);
// and, where the kernel offers transparent huge pages on request (THP "madvise"), the heap's first
// ~270 MiB (its top pad) is advised as huge pages, as glibc.malloc.hugetlb=1 would: a first call
// then faults its images, Census and LSD buffers in 2 MiB at a time, not 4 KiB (a fresh depth
// run's LSD took 2.0x its steady time on 4 KiB faults, 1.05x on huge pages; heap growth beyond
// that mapping stays on 4 KiB pages).
// Resident memory therefore stays at its peak instead of falling between calls. Opt out with the
// environment variable SKYSWEEP_MALLOC=system, or by setting glibc.malloc.* in GLIBC_TUNABLES (a
// user's own tunables are left as they are).
#pragma once

#include <cstddef>
#include <string>

namespace skysweep {

struct AllocatorPolicy {
  bool tuned = false;  // the thresholds above were applied
  std::string reason;  // why not, when not ("SKYSWEEP_MALLOC=system", "GLIBC_TUNABLES", ...)
  std::size_t heap_huge_page_bytes = 0;  // heap bytes advised as transparent huge pages
};

// Applies the policy once per process (later calls return the first result). Thread-safe.
AllocatorPolicy TuneAllocator();

}  // namespace skysweep
