#include "skysweep/core/parallel.h"

#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

namespace skysweep {
namespace {
std::atomic<int> g_default_threads{0};
}

int DefaultNumThreads() {
  const int n = g_default_threads.load();
  if (n > 0) return n;
  return std::max(1u, std::thread::hardware_concurrency());
}

void SetDefaultNumThreads(int num_threads) { g_default_threads.store(std::max(0, num_threads)); }

int ResolveNumThreads(int num_threads) {
  return num_threads <= 0 ? DefaultNumThreads() : num_threads;
}

void ParallelFor(int begin, int end, int grain, int num_threads,
                 const std::function<void(int, int)>& fn) {
  ParallelFor(begin, end, grain, num_threads, fn, {});
}

void ParallelFor(int begin, int end, int grain, int num_threads,
                 const std::function<void(int, int)>& fn, const std::function<void()>& until_free) {
  if (end <= begin) return;
  grain = std::max(1, grain);
  const int num_chunks = (end - begin + grain - 1) / grain;
  const int threads = std::min(ResolveNumThreads(num_threads), num_chunks);
  if (threads <= 1) {
    for (int c = 0; c < num_chunks; ++c)
      fn(begin + c * grain, std::min(end, begin + (c + 1) * grain));
    return;
  }
  std::atomic<int> next{0};
  std::exception_ptr error;
  std::mutex error_mutex;
  auto worker = [&](bool late) {
    if (late && until_free) {
      try {
        until_free();
      } catch (...) {
        return;  // the caller's own wait reports the failure
      }
    }
    for (;;) {
      const int c = next.fetch_add(1);
      if (c >= num_chunks) return;
      try {
        fn(begin + c * grain, std::min(end, begin + (c + 1) * grain));
      } catch (...) {
        std::lock_guard<std::mutex> lock(error_mutex);
        if (!error) error = std::current_exception();
        next.store(num_chunks);
      }
    }
  };
  std::vector<std::thread> pool;
  pool.reserve(threads - 1);
  for (int t = 1; t < threads; ++t) pool.emplace_back(worker, true);
  worker(false);
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

}  // namespace skysweep
