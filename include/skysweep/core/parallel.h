// Deterministic parallel loops.
//
// ParallelFor splits [begin, end) into fixed chunks whose boundaries depend only on the range and
// `grain`, never on the thread count, so any per-chunk computation gives identical results with
// 1 or N threads (the house rule; OpenCV's StereoSGBM uses fixed stripes the same way).
#pragma once

#include <functional>

namespace skysweep {

// Number of worker threads used when a caller passes 0 (default: hardware concurrency).
int DefaultNumThreads();
void SetDefaultNumThreads(int num_threads);  // 0 restores the hardware default
// Resolves a requested thread count: 0 -> DefaultNumThreads(), otherwise clamped to >= 1.
int ResolveNumThreads(int num_threads);

// Calls fn(chunk_begin, chunk_end) for consecutive chunks of `grain` indices (the last may be
// shorter) on up to `num_threads` threads (0 = default). Exceptions from fn are rethrown (first
// one).
void ParallelFor(int begin, int end, int grain, int num_threads,
                 const std::function<void(int, int)>& fn);
// The same, but only the calling thread starts at once: the other workers first call
// `until_free()` (which blocks until their core is free, e.g. until a concurrent task ends) and
// then take the chunks that are left. Same chunks, so the same results. Returns once every
// worker is done, the late ones included.
void ParallelFor(int begin, int end, int grain, int num_threads,
                 const std::function<void(int, int)>& fn, const std::function<void()>& until_free);

}  // namespace skysweep
