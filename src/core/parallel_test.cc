#include "skysweep/core/parallel.h"

#include <gtest/gtest.h>

#include <atomic>
#include <numeric>
#include <stdexcept>
#include <thread>
#include <vector>

namespace skysweep {
namespace {

TEST(ParallelTest, CoversRangeOnceWithFixedChunks) {
  for (int threads : {1, 2, 5}) {
    std::vector<int> hits(1003, 0);
    std::vector<std::pair<int, int>> chunks(1003);
    ParallelFor(0, 1003, 64, threads, [&](int b, int e) {
      for (int i = b; i < e; ++i) {
        hits[i]++;
        chunks[i] = {b, e};
      }
    });
    for (int i = 0; i < 1003; ++i) {
      EXPECT_EQ(hits[i], 1);
      EXPECT_EQ(chunks[i].first, i / 64 * 64);  // boundaries independent of the thread count
    }
  }
}

TEST(ParallelTest, PropagatesExceptions) {
  EXPECT_THROW(ParallelFor(0, 100, 1, 2,
                           [](int b, int) {
                             if (b == 37) throw std::runtime_error("boom");
                           }),
               std::runtime_error);
}

// Late workers: the caller starts alone; the others wait in until_free (here until the caller
// has done some chunks) and take what is left. Every index once, same chunks; a throwing
// until_free only keeps its worker out.
TEST(ParallelTest, LateWorkersJoinWhenFreeAndCoverTheRest) {
  for (int threads : {1, 2, 4}) {
    std::vector<int> hits(997, 0);
    std::atomic<int> done{0}, waits{0};
    ParallelFor(
        0, 997, 8, threads,
        [&](int b, int e) {
          for (int i = b; i < e; ++i) hits[i]++;
          done.fetch_add(1);
        },
        [&] {
          waits.fetch_add(1);
          while (done.load() < 10) std::this_thread::yield();
        });
    for (int i = 0; i < 997; ++i) EXPECT_EQ(hits[i], 1) << i;
    EXPECT_EQ(waits.load(), threads - 1);
  }
  std::vector<int> hits(100, 0);
  ParallelFor(
      0, 100, 1, 3, [&](int b, int) { hits[b]++; },
      [] { throw std::runtime_error("core never frees"); });
  for (int h : hits) EXPECT_EQ(h, 1);
}

// A consumer waits for the first tasks only: task 1 is held back until the consumer has seen
// task 0's result.
TEST(OrderedTasksTest, WaitForReturnsOnceTheFirstTasksAreDone) {
  OrderedTasks tasks;
  std::vector<int> out(4, 0);
  std::atomic<bool> release{false};
  tasks.Start(
      4,
      [&](int k) {
        if (k == 1)
          while (!release.load()) std::this_thread::yield();
        out[k] = k + 10;
      },
      true);
  tasks.WaitFor(0);
  EXPECT_EQ(out[0], 10);
  EXPECT_TRUE(tasks.Running());
  release.store(true);
  tasks.WaitForAll();
  EXPECT_FALSE(tasks.Running());
  EXPECT_EQ(out, (std::vector<int>{10, 11, 12, 13}));
  tasks.WaitFor(-1);  // no-op
  tasks.WaitFor(99);  // clamped to the last task
}

TEST(OrderedTasksTest, AFailedTaskStopsTheRestAndIsRethrownWhereNeeded) {
  for (const bool background : {true, false}) {
    OrderedTasks tasks;
    std::vector<int> ran;
    tasks.Start(
        5,
        [&](int k) {
          if (k == 2) throw std::runtime_error("task 2");
          ran.push_back(k);
        },
        background);
    tasks.WaitFor(1);
    EXPECT_THROW(tasks.WaitFor(2), std::runtime_error);
    EXPECT_THROW(tasks.WaitForAll(), std::runtime_error);
    tasks.WaitUntilIdle();
    EXPECT_FALSE(tasks.Running());
    EXPECT_EQ(ran, (std::vector<int>{0, 1}));
    // Restartable after a failure.
    int count = 0;
    tasks.Start(
        3, [&](int) { ++count; }, background);
    tasks.WaitForAll();
    EXPECT_EQ(count, 3);
  }
}

TEST(ParallelTest, EmptyRangeDoesNothing) {
  int calls = 0;
  ParallelFor(5, 5, 1, 2, [&](int, int) { ++calls; });
  EXPECT_EQ(calls, 0);
  EXPECT_GE(ResolveNumThreads(0), 1);
  EXPECT_EQ(ResolveNumThreads(3), 3);
}

}  // namespace
}  // namespace skysweep
