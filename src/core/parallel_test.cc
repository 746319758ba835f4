#include "skysweep/core/parallel.h"

#include <gtest/gtest.h>

#include <atomic>
#include <numeric>
#include <stdexcept>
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

TEST(ParallelTest, EmptyRangeDoesNothing) {
  int calls = 0;
  ParallelFor(5, 5, 1, 2, [&](int, int) { ++calls; });
  EXPECT_EQ(calls, 0);
  EXPECT_GE(ResolveNumThreads(0), 1);
  EXPECT_EQ(ResolveNumThreads(3), 3);
}

}  // namespace
}  // namespace skysweep
