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

void OrderedTasks::Start(int n, std::function<void(int)> task, bool background) {
  Join();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    n_ = std::max(0, n);
    done_ = 0;
    failed_ = -1;
    error_ = nullptr;
  }
  auto run = [this, task = std::move(task)] {
    for (int k = 0; k < n_; ++k) {
      try {
        task(k);
      } catch (...) {
        std::lock_guard<std::mutex> lock(mutex_);
        failed_ = k;
        error_ = std::current_exception();
        changed_.notify_all();
        return;
      }
      std::lock_guard<std::mutex> lock(mutex_);
      done_ = k + 1;
      changed_.notify_all();
    }
  };
  if (background && n_ > 0) {
    thread_ = std::thread(run);
  } else {
    run();
  }
}

void OrderedTasks::WaitFor(int k) {
  std::unique_lock<std::mutex> lock(mutex_);
  k = std::min(k, n_ - 1);
  if (k < 0) return;
  changed_.wait(lock, [&] { return done_ > k || failed_ >= 0; });
  if (failed_ >= 0 && failed_ <= k) std::rethrow_exception(error_);
}

void OrderedTasks::WaitUntilIdle() noexcept {
  std::unique_lock<std::mutex> lock(mutex_);
  changed_.wait(lock, [&] { return done_ == n_ || failed_ >= 0; });
}

bool OrderedTasks::Running() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return done_ < n_ && failed_ < 0;
}

void OrderedTasks::Join() noexcept {
  if (thread_.joinable()) thread_.join();
}

}  // namespace skysweep
