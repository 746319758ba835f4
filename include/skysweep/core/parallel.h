// Deterministic parallel loops.
//
// ParallelFor splits [begin, end) into fixed chunks whose boundaries depend only on the range and
// `grain`, never on the thread count, so any per-chunk computation gives identical results with
// 1 or N threads (the house rule; OpenCV's StereoSGBM uses fixed stripes the same way).
#pragma once

#include <condition_variable>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>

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

// Runs task(0), task(1), ..., task(n - 1) in order on a thread of its own, so a consumer can start
// on the results of the first tasks while the later ones run (the LSD masks of a key-frame's
// coarse passes: each pass waits for its own mask only). A task that throws stops the rest; the
// WaitFor that needs its result rethrows the exception.
class OrderedTasks {
 public:
  OrderedTasks() = default;
  OrderedTasks(const OrderedTasks&) = delete;
  OrderedTasks& operator=(const OrderedTasks&) = delete;
  ~OrderedTasks() { Join(); }

  // Waits for the previous tasks (without throwing), then starts these: on the thread when
  // `background`, else all of them at once on the caller's (rethrowing a failure from WaitFor).
  void Start(int n, std::function<void(int)> task, bool background);
  // Blocks until tasks 0..k are done; rethrows the exception of a failed task <= k. No-op for
  // k < 0 or without tasks.
  void WaitFor(int k);
  void WaitForAll() { WaitFor(n_ - 1); }
  // Blocks until the thread has nothing left to run (done or stopped by a failure); never throws.
  void WaitUntilIdle() noexcept;
  // The thread still has tasks to run.
  bool Running() const;

 private:
  void Join() noexcept;

  mutable std::mutex mutex_;
  std::condition_variable changed_;
  int n_ = 0;
  int done_ = 0;     // tasks 0..done_ - 1 are done
  int failed_ = -1;  // the task that threw, or -1
  std::exception_ptr error_;
  std::thread thread_;
};

}  // namespace skysweep
