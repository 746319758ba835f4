// SGM domain planning, merging and fusion (domains.h).
#include "domains.h"

#include <gtest/gtest.h>

namespace skysweep::depth {
namespace {

TEST(DomainsTest, NoRoisIsTheFullImage) {
  const std::vector<SgmDomain> d = PlanDomains({}, 200, 100, 100, 50, 16);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].rect, (PixelRect{0, 0, 100, 50}));
  ASSERT_EQ(d[0].boxes.size(), 1u);
  EXPECT_EQ(d[0].boxes[0], d[0].rect);
}

TEST(DomainsTest, BoxesScaledGrownAndClipped) {
  // Input 200x100, processing 100x50: boxes halve; the margin is in processing pixels.
  const std::vector<Roi> rois = {Roi{20, 10, 60, 30}, Roi{180, 80, 200, 100},
                                 Roi{150, 20, 150, 40}};
  const std::vector<SgmDomain> d = PlanDomains(rois, 200, 100, 100, 50, 4);
  ASSERT_EQ(d.size(), 2u);  // the third box has no width
  EXPECT_EQ(d[0].boxes[0], (PixelRect{10, 5, 30, 15}));
  EXPECT_EQ(d[0].rect, (PixelRect{6, 1, 34, 19}));
  EXPECT_EQ(d[1].boxes[0], (PixelRect{90, 40, 100, 50}));
  EXPECT_EQ(d[1].rect, (PixelRect{86, 36, 100, 50}));  // clipped to the image
}

TEST(DomainsTest, MergesOnlyWhenTheBoundingRectangleAddsLittle) {
  // Two boxes overlapping by most of their area merge (boxes in order); two overlapping only at
  // a corner stay apart (their bounding rectangle is far larger than their union).
  std::vector<SgmDomain> d = {{{0, 0, 10, 10}, {{0, 0, 10, 10}}, {0}},
                              {{1, 0, 11, 10}, {{1, 0, 11, 10}}, {0}},
                              {{50, 50, 60, 60}, {{50, 50, 60, 60}}, {0}},
                              {{59, 59, 69, 69}, {{59, 59, 69, 69}}, {0}}};
  MergeOverlappingDomains(&d);
  ASSERT_EQ(d.size(), 3u);
  EXPECT_EQ(d[0].rect, (PixelRect{0, 0, 11, 10}));
  ASSERT_EQ(d[0].boxes.size(), 2u);
  EXPECT_EQ(d[0].boxes[1], (PixelRect{1, 0, 11, 10}));
  EXPECT_EQ(d[1].rect, (PixelRect{50, 50, 60, 60}));
  EXPECT_EQ(d[2].rect, (PixelRect{59, 59, 69, 69}));
}

TEST(DomainsTest, MergingRepeatsUntilNoPairQualifies) {
  // A chain: 0+1 merge first; the merged rectangle then overlaps 2 enough to take it too.
  std::vector<SgmDomain> d = {{{0, 0, 10, 10}, {{0, 0, 10, 10}}, {0}},
                              {{2, 0, 12, 10}, {{2, 0, 12, 10}}, {0}},
                              {{4, 0, 14, 10}, {{4, 0, 14, 10}}, {0}}};
  MergeOverlappingDomains(&d);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].rect, (PixelRect{0, 0, 14, 10}));
  EXPECT_EQ(d[0].boxes.size(), 3u);
}

TEST(DomainsTest, PlannedDomainsRememberTheirRois) {
  // RoI 1 lies outside the image and is dropped; 0 and 2 overlap and merge.
  const std::vector<Roi> rois = {{10, 10, 50, 50}, {100, 100, 101, 101}, {12, 12, 52, 52}};
  const std::vector<SgmDomain> d = PlanDomains(rois, 100, 100, 100, 100, 0);
  ASSERT_EQ(d.size(), 1u);
  EXPECT_EQ(d[0].rois, (std::vector<int>{0, 2}));
  EXPECT_EQ(PlanDomains({}, 100, 100, 50, 50, 0)[0].rois, (std::vector<int>{-1}));
}

TEST(DomainsTest, MergeOverlappingRectsKeepsDisjointOnesApart) {
  std::vector<PixelRect> r = {{0, 0, 10, 10}, {2, 0, 12, 10}, {40, 40, 50, 50}, {5, 5, 5, 9}};
  MergeOverlappingRects(&r);
  EXPECT_EQ(r, (std::vector<PixelRect>{{0, 0, 12, 10}, {40, 40, 50, 50}}));
}

TEST(DomainsTest, FuseKeepsTheHigherConfidenceAndTheEarlierOnTies) {
  ImageF32 index(6, 4), conf(6, 4), depth(6, 4);
  index.Fill(-1.0f);
  conf.Fill(-1.0f);
  depth.Fill(0.0f);
  const DepthMaps out{index.view(), conf.view(), depth.view()};
  // Domain A: rect (0,0)-(4,4), box (1,1)-(4,3); confidence 0.5, index 3.
  const SgmDomain a{{0, 0, 4, 4}, {{1, 1, 4, 3}}, {0}};
  ImageF32 ai(4, 4), ac(4, 4), ad(4, 4);
  ai.Fill(3.0f);
  ac.Fill(0.5f);
  ad.Fill(30.0f);
  FuseDomain(a, {ai.view(), ac.view(), ad.view()}, out);
  // Domain B: rect (2,0)-(6,4), box (2,1)-(6,3); confidence 0.5 (tie) at x = 2, 0.9 at x >= 3.
  const SgmDomain b{{2, 0, 6, 4}, {{2, 1, 6, 3}}, {0}};
  ImageF32 bi(4, 4), bc(4, 4), bd(4, 4);
  bi.Fill(7.0f);
  bc.Fill(0.9f);
  bd.Fill(70.0f);
  for (int y = 0; y < 4; ++y) bc(0, y) = 0.5f;
  FuseDomain(b, {bi.view(), bc.view(), bd.view()}, out);
  EXPECT_EQ(index(0, 1), -1.0f);  // outside both boxes
  EXPECT_EQ(conf(0, 1), -1.0f);
  EXPECT_EQ(index(1, 1), 3.0f);  // only A
  EXPECT_EQ(index(2, 2), 3.0f);  // tie: the earlier domain
  EXPECT_EQ(index(3, 1), 7.0f);  // B is more confident
  EXPECT_EQ(conf(3, 1), 0.9f);
  EXPECT_EQ(depth(3, 1), 70.0f);  // depth follows the winner (per-domain plane sets)
  EXPECT_EQ(depth(2, 2), 30.0f);
  EXPECT_EQ(index(5, 2), 7.0f);   // only B
  EXPECT_EQ(index(3, 0), -1.0f);  // in B's rect but not in its box
}

}  // namespace
}  // namespace skysweep::depth
