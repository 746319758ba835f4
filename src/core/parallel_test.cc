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

TEST(ParallelTest, EmptyRangeDoesNothing) {
  int calls = 0;
  ParallelFor(5, 5, 1, 2, [&](int, int) { ++calls; });
  EXPECT_EQ(calls, 0);
  EXPECT_GE(ResolveNumThreads(0), 1);
  EXPECT_EQ(ResolveNumThreads(3), 3);
}

}  // namespace
}  // namespace skysweep
