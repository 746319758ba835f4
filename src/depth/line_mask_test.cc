// LSD line mask (line_mask.h).
#include "line_mask.h"

#include <gtest/gtest.h>

namespace skysweep::depth {
namespace {

// 80 x 60 gray image, dark left half, bright right half: one vertical edge between x = 39, 40.
ImageU8 StepImage() {
  ImageU8 g(80, 60, 1, 96);  // padded stride
  for (int y = 0; y < 60; ++y)
    for (int x = 0; x < 80; ++x) g(x, y) = x < 40 ? 40 : 200;
  return g;
}

int Column(const std::vector<std::uint8_t>& mask, const PixelRect& r, int x) {
  int n = 0;
  for (int y = 0; y < r.height(); ++y) n += mask[static_cast<std::size_t>(y) * r.width() + x] != 0;
  return n;
}

TEST(LineMaskTest, MarksTheEdgeInsideTheRect) {
  const ImageU8 g = StepImage();
  const PixelRect rect{20, 10, 60, 50};
  std::vector<std::uint8_t> mask = {1, 2, 3};  // overwritten
  LineMask(g.view(), rect, 8.0, 1, &mask);
  ASSERT_EQ(mask.size(), static_cast<std::size_t>(rect.width() * rect.height()));
  // The edge at image x = 39.5 lies at rect column 19 or 20; most rows are marked there.
  EXPECT_GT(Column(mask, rect, 19) + Column(mask, rect, 20), rect.height() * 3 / 4);
  for (int x : {0, 5, 12, 28, 35, 39}) EXPECT_EQ(Column(mask, rect, x), 0) << x;
  for (std::uint8_t m : mask) EXPECT_TRUE(m == 0 || m == 255);
}

TEST(LineMaskTest, ShortSegmentsAreIgnoredAndFlatImagesGiveNothing) {
  const ImageU8 g = StepImage();
  const PixelRect rect{20, 10, 60, 50};
  std::vector<std::uint8_t> mask;
  LineMask(g.view(), rect, 1000.0, 1, &mask);
  for (std::uint8_t m : mask) EXPECT_EQ(m, 0);
  ImageU8 flat(80, 60);
  flat.Fill(128);
  LineMask(flat.view(), rect, 0.0, 3, &mask);
  for (std::uint8_t m : mask) EXPECT_EQ(m, 0);
}

TEST(LineMaskTest, SeesTheEdgeJustOutsideTheRectThroughTheMargin) {
  // The rect is 10 rows high, so the edge inside it is shorter than the 20-pixel minimum; LSD
  // sees it in the rect grown by kLineMaskMargin (26 rows), where it is long enough to be kept.
  const ImageU8 g = StepImage();
  const PixelRect rect{30, 20, 50, 30};
  std::vector<std::uint8_t> mask;
  LineMask(g.view(), rect, 20.0, 1, &mask);
  EXPECT_GT(Column(mask, rect, 9) + Column(mask, rect, 10), rect.height() / 2);
}

}  // namespace
}  // namespace skysweep::depth
