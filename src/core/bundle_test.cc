#include "skysweep/core/bundle.h"

#include <gtest/gtest.h>

#include "skysweep/core/error.h"

namespace skysweep {
namespace {

TEST(BundleTest, SubsetsAreLeftAndRightInTime) {
  // matching = ref-2, ref-1, ref+1, ref+2
  EXPECT_EQ(Bundle::kLeft[0], 1);   // ref-1
  EXPECT_EQ(Bundle::kLeft[1], 0);   // ref-2
  EXPECT_EQ(Bundle::kRight[0], 2);  // ref+1
  EXPECT_EQ(Bundle::kRight[1], 3);  // ref+2
  Bundle b;
  for (int i = 0; i < 4; ++i) b.matching[i].name = std::to_string(i);
  EXPECT_EQ(b.Left(0).name, "1");
  EXPECT_EQ(b.Right(1).name, "3");
}

TEST(BundleTest, SelectsTwoBeforeAndTwoAfter) {
  const BundleIndices b = SelectBundle(8, 3);
  EXPECT_EQ(b.reference, 3);
  EXPECT_EQ(b.matching, (std::array<int, 4>{1, 2, 4, 5}));
  EXPECT_THROW(SelectBundle(8, 1), InputError);
  EXPECT_THROW(SelectBundle(8, 6), InputError);
  EXPECT_THROW(SelectBundle(4, 2), InputError);
}

TEST(BundleTest, SelectsByNameOrExplicitViews) {
  const std::vector<std::string> seq = {"a.png", "b.png", "c.png", "d.png", "e.png", "f.png"};
  const BundleIndices b = SelectBundle(seq, "c.png");
  EXPECT_EQ(b.matching, (std::array<int, 4>{0, 1, 3, 4}));
  const BundleIndices v = SelectBundle(seq, "c.png", {"a.png", "b.png", "e.png", "f.png"});
  EXPECT_EQ(v.matching, (std::array<int, 4>{0, 1, 4, 5}));
  EXPECT_THROW(SelectBundle(seq, "zz.png"), InputError);
  EXPECT_THROW(SelectBundle(seq, "c.png", {"a.png", "b.png", "e.png"}), InputError);
  EXPECT_THROW(SelectBundle(seq, "c.png", {"a.png", "c.png", "e.png", "f.png"}), InputError);
  EXPECT_THROW(SelectBundle(seq, "c.png", {"a.png", "a.png", "e.png", "f.png"}), InputError);
}

}  // namespace
}  // namespace skysweep
