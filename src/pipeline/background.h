// Two helpers that move work off the pipeline's main thread with bounded memory:
//   BackgroundProducer<T>: a thread calls `produce` until it returns nullopt and queues up to
//     `capacity` results ahead of the consumer (the decode-ahead of frames);
//   BackgroundConsumer<T>: a thread calls `consume` on each submitted item in submission order,
//     with at most `capacity` items waiting (the writing of finished key-frames).
// An exception on the thread is rethrown on the calling thread, in order: by Next() where the
// item would have been, by the next Submit() or by Finish(). Destruction closes the queue and
// joins the thread (a consumer first finishes what was submitted).
// Both threads run at a lower priority (nice + 10): they fill the cores the computation leaves
// idle instead of preempting it. The detector's OpenMP threads wait for their slowest member at
// every barrier, so one of them preempted by a PNG encoder costs the whole team (measured: 200-225
// instead of 85-110 ms per detection in `skysweep run` on two cores). The bounded queues keep the
// throughput: a starved writer blocks the main thread's next Submit, which frees a core.
#pragma once

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <exception>
#include <functional>
#include <mutex>
#include <optional>
#include <thread>
#include <utility>

#include "bounded_queue.h"

namespace skysweep::pipeline {

// Lowers the calling thread's priority by `increment` nice levels (Linux: per thread; no effect
// where the call fails).
inline void LowerThisThreadPriority(int increment = 10) {
#ifdef __linux__
  const id_t tid = static_cast<id_t>(::gettid());
  errno = 0;
  const int current = ::getpriority(PRIO_PROCESS, tid);
  if (errno == 0) ::setpriority(PRIO_PROCESS, tid, std::min(19, current + increment));
#else
  (void)increment;
#endif
}

template <typename T>
class BackgroundProducer {
 public:
  BackgroundProducer(std::size_t capacity, std::function<std::optional<T>()> produce)
      : queue_(capacity), produce_(std::move(produce)), thread_([this] { Loop(); }) {}
  ~BackgroundProducer() {
    queue_.Close();
    thread_.join();
  }
  BackgroundProducer(const BackgroundProducer&) = delete;
  BackgroundProducer& operator=(const BackgroundProducer&) = delete;

  // The next item in production order; nullopt at the end.
  std::optional<T> Next() {
    std::optional<Item> item = queue_.Pop();
    if (!item) return std::nullopt;
    if (item->error) std::rethrow_exception(item->error);
    return std::move(item->value);
  }

 private:
  struct Item {
    std::optional<T> value;
    std::exception_ptr error;
  };
  void Loop() {
    LowerThisThreadPriority();
    for (;;) {
      Item item;
      try {
        item.value = produce_();
      } catch (...) {
        item.error = std::current_exception();
      }
      const bool last = !item.value || item.error;
      if (item.error)
        queue_.Push(std::move(item));
      else if (item.value && !queue_.Push(std::move(item)))
        return;  // closed by the consumer
      if (last) break;
    }
    queue_.Close();  // Pop drains what is queued, then reports the end
  }

  BoundedQueue<Item> queue_;
  std::function<std::optional<T>()> produce_;
  std::thread thread_;
};

template <typename T>
class BackgroundConsumer {
 public:
  BackgroundConsumer(std::size_t capacity, std::function<void(T&)> consume)
      : queue_(capacity), consume_(std::move(consume)), thread_([this] { Loop(); }) {}
  ~BackgroundConsumer() {
    queue_.Close();
    if (thread_.joinable()) thread_.join();
  }
  BackgroundConsumer(const BackgroundConsumer&) = delete;
  BackgroundConsumer& operator=(const BackgroundConsumer&) = delete;

  // Queues `item` (blocks while `capacity` items wait); rethrows an earlier failure.
  void Submit(T item) {
    RethrowFailure();
    queue_.Push(std::move(item));
  }
  // Waits until everything submitted is consumed; rethrows a failure. Submit is not allowed after.
  void Finish() {
    queue_.Close();
    if (thread_.joinable()) thread_.join();
    RethrowFailure();
  }

 private:
  void Loop() {
    LowerThisThreadPriority();
    while (std::optional<T> item = queue_.Pop()) {
      try {
        consume_(*item);
      } catch (...) {
        std::lock_guard<std::mutex> lock(mutex_);
        error_ = std::current_exception();
        queue_.Close();
        return;
      }
    }
  }
  void RethrowFailure() {
    std::lock_guard<std::mutex> lock(mutex_);
    if (error_) std::rethrow_exception(std::exchange(error_, nullptr));
  }

  BoundedQueue<T> queue_;
  std::function<void(T&)> consume_;
  std::mutex mutex_;
  std::exception_ptr error_;
  std::thread thread_;
};

}  // namespace skysweep::pipeline
