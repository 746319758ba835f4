#include "skysweep/io/roi_mask.h"

#include <gtest/gtest.h>

namespace skysweep {
namespace {

int Count(const ImageU8& m) {
  int n = 0;
  for (int y = 0; y < m.height(); ++y)
    for (int x = 0; x < m.width(); ++x) n += m(x, y) != 0;
  return n;
}

TEST(RoiMaskTest, FillOutlineTakesPixelsWhoseCentreIsInside) {
  ImageU8 m(10, 8, 1);
  m.Fill(0);
  // The square [2, 5) x [1, 4): exactly the 3 x 3 pixels 2..4 x 1..3.
  FillOutline({{{2, 1}, {5, 1}, {5, 4}, {2, 4}}}, MaskGrid{}, 7, &m);
  EXPECT_EQ(Count(m), 9);
  EXPECT_EQ(m(2, 1), 7);
  EXPECT_EQ(m(4, 3), 7);
  EXPECT_EQ(m(5, 3), 0);
  // Shrunk by 0.4 px on each side the square still holds the same centres; by 0.6 it does not.
  m.Fill(0);
  FillOutline({{{2.4, 1.4}, {4.6, 1.4}, {4.6, 3.6}, {2.4, 3.6}}}, MaskGrid{}, 1, &m);
  EXPECT_EQ(Count(m), 9);
  m.Fill(0);
  FillOutline({{{2.6, 1.6}, {4.4, 1.6}, {4.4, 3.4}, {2.6, 3.4}}}, MaskGrid{}, 1, &m);
  EXPECT_EQ(Count(m), 1);  // only the centre pixel (3, 2)
  EXPECT_EQ(m(3, 2), 1);
  // A coarser grid: pixel (i, j) covers [10 + 2 i, 12 + 2 i) x [20 + 2 j, ...).
  ImageU8 g(4, 4, 1);
  g.Fill(0);
  FillOutline({{{10, 20}, {14, 20}, {14, 24}, {10, 24}}}, MaskGrid{10, 20, 2, 2}, 1, &g);
  EXPECT_EQ(Count(g), 4);
  EXPECT_EQ(g(1, 1), 1);
  EXPECT_EQ(g(2, 2), 0);
  // Vertices far outside the grid are harmless.
  g.Fill(0);
  FillOutline({{{-1e12, -1e12}, {1e12, -1e12}, {1e12, 1e12}}}, MaskGrid{}, 1, &g);
  EXPECT_GT(Count(g), 0);
}

TEST(RoiMaskTest, TraceGivesTheComponentsBack) {
  ImageU8 m(20, 12, 1);
  m.Fill(0);
  for (int y = 2; y < 7; ++y)
    for (int x = 3; x < 9; ++x) m(x, y) = 1;  // a rectangle
  for (int y = 4; y < 10; ++y)
    for (int x = 12 + (y - 4); x < 18; ++x) m(x, y) = 255;  // a staircase triangle
  m(0, 11) = 1;                                             // a single pixel
  const std::vector<Polygon> all = TraceOutline(m.view(), MaskGrid{}, 0);
  ASSERT_EQ(all.size(), 3u);
  ImageU8 back(20, 12, 1);
  back.Fill(0);
  FillOutline(all, MaskGrid{}, 1, &back);
  for (int y = 0; y < 12; ++y)
    for (int x = 0; x < 20; ++x) EXPECT_EQ(back(x, y) != 0, m(x, y) != 0) << x << "," << y;
  // The rectangle's vertices lie a quarter pixel inside its edges.
  const std::vector<Polygon> big = TraceOutline(m.view(), MaskGrid{}, 0, 2);
  ASSERT_EQ(big.size(), 2u);  // the single pixel is dropped
  double min_x = 1e9, max_x = -1e9;
  for (const Polygon& p : big)
    for (const auto& v : p)
      if (v[1] < 7) min_x = std::min(min_x, v[0]), max_x = std::max(max_x, v[0]);
  EXPECT_DOUBLE_EQ(min_x, 3.25);
  // On a grid of 4-px cells offset by (100, 50) the same shapes come out scaled.
  const std::vector<Polygon> scaled = TraceOutline(m.view(), MaskGrid{100, 50, 4, 4}, 0);
  ASSERT_EQ(scaled.size(), 3u);
  for (const Polygon& p : scaled)
    for (const auto& v : p) EXPECT_GE(v[0], 100.0);
  // Simplification keeps the shape within the tolerance and drops staircase vertices.
  const std::vector<Polygon> simple = TraceOutline(m.view(), MaskGrid{}, 1.0, 2);
  std::size_t n0 = 0, n1 = 0;
  for (const Polygon& p : big) n0 += p.size();
  for (const Polygon& p : simple) n1 += p.size();
  EXPECT_LT(n1, n0);
}

TEST(RoiMaskTest, LabelImageAndKeepMask) {
  std::vector<Roi> rois(3);
  rois[0] = Roi{2, 2, 8, 8, 0.9f};
  rois[0].outline = {{{2, 2}, {5, 2}, {5, 5}, {2, 5}}};  // 3 x 3 pixels of the 6 x 6 box
  rois[1] = Roi{4, 4, 10, 10, 0.8f};
  rois[1].outline = {{{4, 4}, {10, 4}, {10, 10}, {4, 10}}};  // the whole box, overlaps roi 0
  rois[2] = Roi{12, 0, 16, 4, 0.7f};                         // no outline
  const ImageU16 labels = RasterizeOutlines(rois, 16, 12);
  EXPECT_EQ(labels(2, 2), 1);
  EXPECT_EQ(labels(4, 4), 1);  // the first RoI wins where outlines overlap
  EXPECT_EQ(labels(5, 5), 2);
  EXPECT_EQ(labels(7, 3), 0);  // in roi 0's box, outside its outline
  EXPECT_EQ(labels(13, 1), 0);
  const ImageU8 keep = OutlineKeepMask(rois, 16, 12);
  EXPECT_EQ(keep(3, 3), 1);   // inside an outline
  EXPECT_EQ(keep(7, 3), 0);   // in a box with an outline, outside every outline
  EXPECT_EQ(keep(7, 7), 1);   // in roi 0's box but inside roi 1's outline
  EXPECT_EQ(keep(13, 1), 1);  // box without outline
  EXPECT_EQ(keep(0, 11), 1);  // outside every box
}

}  // namespace
}  // namespace skysweep
