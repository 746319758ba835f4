#include "skysweep/pipeline/key_frames.h"

#include <gtest/gtest.h>

#include <vector>

#include "skysweep/core/error.h"

namespace skysweep {
namespace {

TEST(KeyFrameSchedulerTest, EmitsEachKeyFrameWhenItsSecondSuccessorArrives) {
  KeyFrameScheduler s(1);
  std::vector<int> emitted_at, refs;
  for (int frame = 0; frame < 9; ++frame) {
    if (auto b = s.Push()) {
      emitted_at.push_back(frame);
      refs.push_back(b->reference);
      EXPECT_EQ(b->matching, (std::array<int, 4>{b->reference - 2, b->reference - 1,
                                                 b->reference + 1, b->reference + 2}));
    }
  }
  EXPECT_EQ(refs, (std::vector<int>{2, 3, 4, 5, 6}));
  EXPECT_EQ(emitted_at, (std::vector<int>{4, 5, 6, 7, 8}));
}

TEST(KeyFrameSchedulerTest, KeyEveryNAndMemoryBound) {
  KeyFrameScheduler s(3);
  std::vector<int> refs;
  for (int frame = 0; frame < 14; ++frame) {
    if (auto b = s.Push()) refs.push_back(b->reference);
    // Never more than five frames held.
    EXPECT_LE(s.num_frames() - s.FirstNeededFrame(), 5) << "after frame " << frame;
    EXPECT_GE(s.FirstNeededFrame(), 0);
  }
  EXPECT_EQ(refs, (std::vector<int>{2, 5, 8, 11}));
  // After frame 13 (index), key-frame 11 was emitted; the next one, 14, needs frames from 12 on.
  EXPECT_EQ(s.FirstNeededFrame(), 12);
}

TEST(KeyFrameSchedulerTest, RejectsBadStep) { EXPECT_THROW(KeyFrameScheduler(0), InputError); }

}  // namespace
}  // namespace skysweep
