// Anchor layout and sizes, and the box encoding round trip (box_coding.h).
#include "skysweep/detect/box_coding.h"

#include <gtest/gtest.h>

#include <array>
#include <vector>

namespace skysweep::detect {
namespace {

TEST(AnchorsTest, LayoutAndSizes) {
  AnchorOptions o;
  o.scales = {2, 8};
  o.ratios = {0.5f, 1, 2};
  const auto a = GenerateAnchors(o, 3, 2);
  ASSERT_EQ(a.size(), 3u * 2u * 6u);
  // cell (x=1, y=1), ratio 1 (index 1), scale 8 (index 1): a = 1*2+1 = 3
  const Box& b = a[(1 * 3 + 1) * 6 + 3];
  EXPECT_FLOAT_EQ(0.5f * (b[0] + b[2]), 24);
  EXPECT_FLOAT_EQ(0.5f * (b[1] + b[3]), 24);
  EXPECT_FLOAT_EQ(b[2] - b[0], 128);
  // ratio 2 = h/w: area kept, h = 2 w
  const Box& c = a[4];
  EXPECT_NEAR((c[2] - c[0]) * (c[3] - c[1]), 32.0f * 32.0f, 1e-2);
  EXPECT_NEAR((c[3] - c[1]) / (c[2] - c[0]), 2.0f, 1e-5);
}

TEST(BoxCodingTest, RoundTrip) {
  const Box anchor = {10, 20, 74, 52};
  const std::array<float, 4> w1 = {1, 1, 1, 1}, w2 = {10, 10, 5, 5};
  for (const Box& box : {Box{12, 18, 80, 60}, Box{0, 0, 5, 7}, Box{30, 30, 300, 90}}) {
    for (const auto& w : {w1, w2}) {
      const Box back = DecodeBox(EncodeBox(box, anchor, w), anchor, w);
      for (int k = 0; k < 4; ++k) EXPECT_NEAR(back[k], box[k], 1e-3);
    }
  }
  const Delta d = EncodeBox({10, 20, 74, 52}, anchor, w1);
  for (float v : d) EXPECT_NEAR(v, 0, 1e-6);
  const Delta e = EncodeBox({42, 20, 106, 52}, anchor, w1);
  EXPECT_NEAR(e[0], 0.5, 1e-6);
  EXPECT_NEAR(BoxIoU({0, 0, 10, 10}, {5, 0, 15, 10}), 1.0f / 3.0f, 1e-6);
}

}  // namespace
}  // namespace skysweep::detect
