// Band-limited stages of the coarse-to-fine sweep (stages.h: PlaneBands, band cost, SgmBand,
// WtaBand; coarse_to_fine.h): against the full-volume stages where the bands span every plane,
// against the full volume at the band planes, and optimized == reference on ragged random bands.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>
#include <vector>

#include "coarse_to_fine.h"
#include "stages.h"

namespace skysweep::depth {

void CostRowsAvx2(const CostInput& in, const PixelRect& rect, int y0, int y1, std::uint8_t* cost);
void CostRowsAvx512(const CostInput& in, const PixelRect& rect, int y0, int y1, std::uint8_t* cost);

namespace {

// Random bands of 16 / 32 / 48 planes (or `fixed` planes) inside num_planes, neighbours' first
// planes jumping by up to +-70 so every shift case of the SIMD kernel occurs.
PlaneBands RandomBands(int n, int num_planes, std::uint32_t seed, int fixed = 0) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> widths(1, 3), jump(-70, 70), small(-3, 3), kind(0, 3);
  PlaneBands b;
  int first = num_planes / 3;
  for (int i = 0; i < n; ++i) {
    const int count = fixed > 0 ? fixed : std::min(num_planes, 16 * widths(rng));
    first += kind(rng) == 0 ? jump(rng) : small(rng);
    first = std::clamp(first, 0, num_planes - count);
    b.first.push_back(static_cast<std::uint16_t>(first));
    b.count.push_back(static_cast<std::uint16_t>(count));
  }
  b.Pack();
  return b;
}

std::vector<std::uint8_t> RandomCosts(std::size_t n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> dist(0, 124);
  std::vector<std::uint8_t> c(n);
  for (auto& v : c) v = static_cast<std::uint8_t>(dist(rng));
  return c;
}

TEST(PlaneBandsTest, PackSetsStartsTotalAndWidest) {
  PlaneBands b;
  b.first = {0, 5, 9};
  b.count = {16, 32, 16};
  b.Pack();
  EXPECT_EQ(b.start, (std::vector<std::uint32_t>{0, 16, 48}));
  EXPECT_EQ(b.total, 64u);
  EXPECT_EQ(b.max_count, 32);
}

TEST(SgmBandTest, FullBandsAreTheExactSgm) {
  const int w = 9, h = 6, D = 32;
  const std::vector<std::uint8_t> cost = RandomCosts(static_cast<std::size_t>(w) * h * D, 3);
  std::vector<std::uint8_t> mask(w * h, 0);
  mask[7] = mask[20] = 1;
  PlaneBands full;
  full.first.assign(w * h, 0);
  full.count.assign(w * h, D);
  full.Pack();
  const SgmParams params{10, 100};
  std::vector<std::uint16_t> exact(w * h * D), band(w * h * D);
  SgmReference(cost.data(), w, h, D, mask.data(), params, exact.data());
  SgmBandReference(cost.data(), full, w, h, mask.data(), params, band.data());
  EXPECT_EQ(band, exact);
}

TEST(SgmBandTest, OptimizedMatchesReferenceOnRaggedBands) {
  for (auto [w, h, D, fixed] : {std::tuple{13, 7, 128, 0}, std::tuple{1, 5, 64, 0},
                                std::tuple{9, 1, 128, 16}, std::tuple{11, 8, 48, 0}}) {
    const PlaneBands bands = RandomBands(w * h, D, w * 31 + h, fixed);
    const std::vector<std::uint8_t> cost = RandomCosts(bands.total, w + h);
    std::vector<std::uint8_t> mask(w * h);
    for (int i = 0; i < w * h; ++i) mask[i] = i % 5 == 0;
    const SgmParams params{10, 100};
    std::vector<std::uint16_t> ref(bands.total), opt(bands.total);
    SgmBandReference(cost.data(), bands, w, h, mask.data(), params, ref.data());
    SgmScratch scratch;
    for (int threads : {1, 2}) {
      std::fill(opt.begin(), opt.end(), 7);
      SgmBand(cost.data(), bands, w, h, mask.data(), params, opt.data(), &scratch, threads);
      ASSERT_EQ(opt, ref) << w << "x" << h << " D " << D << " threads " << threads;
    }
  }
}

TEST(SgmBandTest, PlanesOutsideThePredecessorsBandCostP2) {
  // Two pixels in a row, disjoint bands: the second's path from the left sees only the P2 term,
  // so L = C + P2 at every plane (minus nothing: the predecessor's minimum cancels).
  PlaneBands b;
  b.first = {0, 32};
  b.count = {16, 16};
  b.Pack();
  std::vector<std::uint8_t> cost(32, 0);
  for (int k = 0; k < 16; ++k) cost[k] = static_cast<std::uint8_t>(k);  // pixel 0: min 0 at plane 0
  for (int k = 0; k < 16; ++k) cost[16 + k] = 5;
  std::vector<std::uint16_t> sum(32);
  SgmBandReference(cost.data(), b, 2, 1, nullptr, SgmParams{10, 100}, sum.data());
  // Pixel 1: 3 paths start at it (L = C = 5 each, 3 directions from above / right are borders),
  // actually every path but the one from the left starts there: 7 x 5 + (5 + 100).
  for (int k = 0; k < 16; ++k) EXPECT_EQ(sum[16 + k], 7 * 5 + 5 + 100) << k;
}

TEST(WtaBandTest, OptimizedMatchesReferenceAndFullBandsAreTheExactWta) {
  const int w = 7, h = 5, D = 64;
  const PlaneBands bands = RandomBands(w * h, D, 11);
  std::mt19937 rng(5);
  std::uniform_int_distribution<int> dist(0, 3000);
  std::vector<std::uint16_t> s(bands.total);
  for (auto& v : s) v = static_cast<std::uint16_t>(dist(rng) / 50 * 50);
  std::vector<std::uint8_t> refinable(D, 1);
  refinable[0] = refinable[D - 1] = refinable[D / 2] = 0;
  ImageF32 i1(w, h), c1(w, h), i2(w, h), c2(w, h);
  WtaBandReference(s.data(), bands, w, h, refinable.data(), true, i1.view(), c1.view());
  WtaBand(s.data(), bands, w, h, refinable.data(), true, i2.view(), c2.view(), 2);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      ASSERT_EQ(i1(x, y), i2(x, y));
      ASSERT_EQ(c1(x, y), c2(x, y));
      const int i = y * w + x;
      EXPECT_GE(i1(x, y), bands.first[i] - 0.5f);
      EXPECT_LE(i1(x, y), bands.first[i] + bands.count[i] - 0.5f);
    }
  }
  PlaneBands full;
  full.first.assign(w * h, 0);
  full.count.assign(w * h, D);
  full.Pack();
  std::vector<std::uint16_t> fs(static_cast<std::size_t>(w) * h * D);
  for (auto& v : fs) v = static_cast<std::uint16_t>(dist(rng) / 50 * 50);
  WtaReference(fs.data(), w, h, D, refinable.data(), true, i1.view(), c1.view());
  WtaBand(fs.data(), full, w, h, refinable.data(), true, i2.view(), c2.view(), 1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) ASSERT_EQ(i1(x, y), i2(x, y));
}

// The band cost of a pixel is the full volume's at the band's planes, in every kernel.
struct BandCostCheck {
  static void Run(const CostInput& full_in, const PixelRect& rect, int num_planes, bool bilinear) {
    CostInput in = full_in;
    in.bilinear = bilinear;
    std::vector<std::uint8_t> full(static_cast<std::size_t>(rect.area()) * num_planes);
    CostVolumeReference(in, rect, full.data());
    const PlaneBands bands = RandomBands(static_cast<int>(rect.area()), num_planes, 17);
    in.bands = &bands;
    std::vector<std::uint8_t> expected(bands.total);
    for (std::size_t i = 0; i < bands.first.size(); ++i)
      for (int k = 0; k < bands.count[i]; ++k)
        expected[bands.start[i] + k] = full[i * num_planes + bands.first[i] + k];
    std::vector<std::uint8_t> got(bands.total);
    CostVolumeReference(in, rect, got.data());
    ASSERT_EQ(got, expected) << "reference";
    std::fill(got.begin(), got.end(), 0xAB);
    CostVolume(in, rect, got.data(), 2);
    ASSERT_EQ(got, expected) << "optimized";
    if (SimdLevel() >= 1) {
      std::fill(got.begin(), got.end(), 0xAB);
      CostRowsAvx2(in, rect, rect.y0, rect.y1, got.data());
      ASSERT_EQ(got, expected) << "avx2";
    }
    if (SimdLevel() >= 2 && !bilinear) {
      std::fill(got.begin(), got.end(), 0xAB);
      CostRowsAvx512(in, rect, rect.y0, rect.y1, got.data());
      ASSERT_EQ(got, expected) << "avx512";
    }
  }
};

TEST(BandCostTest, BandsEqualTheFullVolumeAtTheirPlanes) {
  const int w = 23, h = 11, D = 64;
  std::mt19937_64 rng(9);
  std::array<Image<std::uint64_t>, 5> census;
  for (auto& c : census) {
    c.Reset(w, h, 1, w + 2);
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) c(x, y) = rng() & ((std::uint64_t{1} << 62) - 1);
  }
  WarpTable table;
  table.num_planes = D;
  for (int v = 0; v < 4; ++v) {
    table.width[v] = w;
    table.height[v] = h;
    for (int k = 0; k < 9; ++k) table.h[v][k].assign(D, 0.0f);
    for (int p = 0; p < D; ++p) {
      const float shift = (v < 2 ? -1.0f : 1.0f) * (v == 0 || v == 3 ? 2.0f : 1.0f) * 0.13f * p;
      table.h[v][0][p] = 1.0f;
      table.h[v][2][p] = shift;
      table.h[v][4][p] = 1.0f;
      table.h[v][8][p] = 1.0f;
    }
  }
  CostInput in;
  in.ref_census = census[0].view();
  for (int v = 0; v < 4; ++v) in.census[v] = census[v + 1].view();
  in.warps = &table;
  const PixelRect rect{2, 1, 21, 10};
  BandCostCheck::Run(in, rect, D, false);
  BandCostCheck::Run(in, rect, D, true);
}

TEST(CoarseToFineTest, CoarsePlaneSetsAndIndexMapping) {
  const std::vector<PlaneSet> fine = {PlaneSet{{0, 0, -1}, 128}, PlaneSet{{0, 0.5, -1}, 32}};
  const std::vector<PlaneSet> coarse = CoarsePlaneSets(fine);
  ASSERT_EQ(coarse.size(), 2u);
  EXPECT_EQ(coarse[0].num_planes, 64);
  EXPECT_EQ(coarse[1].num_planes, 16);
  const CoarseToFineIndex to_fine(fine);
  EXPECT_FLOAT_EQ(to_fine(0.0f), 0.0f);
  EXPECT_FLOAT_EQ(to_fine(63.0f), 127.0f);  // last coarse plane of set 0 = last fine plane
  EXPECT_FLOAT_EQ(to_fine(64.0f), 128.0f);  // first plane of set 1
  EXPECT_FLOAT_EQ(to_fine(79.0f), 159.0f);  // its last
  EXPECT_NEAR(to_fine(31.5f), 31.5f * 127.0f / 63.0f, 1e-4);
  EXPECT_EQ(CoarseRect(PixelRect{3, 2, 11, 9}, 50, 50), (PixelRect{1, 1, 6, 5}));
}

// A coarse pass over a wider range than the fine planes': the same depth maps to the same fine
// index, depths outside the fine range clamp to its ends.
TEST(CoarseToFineTest, IndexMappingBetweenRanges) {
  const std::vector<PlaneSet> fine = {PlaneSet{{0, 0, -1}, 128}};
  const DepthRange coarse_range{10, 100}, fine_range{20, 40};
  const CoarseToFineIndex to_fine(fine, coarse_range, fine_range);
  // Coarse index of depth z over 64 planes: 63 * (1/10 - 1/z) / (1/10 - 1/100).
  auto coarse_index = [](double z) { return 63.0 * (0.1 - 1 / z) / (0.1 - 0.01); };
  auto fine_index = [](double z) { return 127.0 * (0.05 - 1 / z) / (0.05 - 0.025); };
  for (const double z : {20.0, 25.0, 30.0, 40.0})
    EXPECT_NEAR(to_fine(static_cast<float>(coarse_index(z))), fine_index(z), 1e-3) << z;
  EXPECT_FLOAT_EQ(to_fine(0.0f), 0.0f);     // 10 m: before the fine range
  EXPECT_FLOAT_EQ(to_fine(63.0f), 127.0f);  // 100 m: beyond it
}

// Coarse sets with plane counts of their own (a coarse pass over a range swept at the image step).
TEST(CoarseToFineTest, IndexMappingWithCoarseSetsOfTheirOwn) {
  const std::vector<PlaneSet> coarse = {PlaneSet{{0, 0, -1}, 20}};
  const std::vector<PlaneSet> fine = {PlaneSet{{0, 0, -1}, 50}};
  const DepthRange coarse_range{10, 100}, fine_range{20, 40};
  const CoarseToFineIndex to_fine(coarse, coarse_range, fine, fine_range);
  auto coarse_index = [](double z) { return 19.0 * (0.1 - 1 / z) / (0.1 - 0.01); };
  auto fine_index = [](double z) { return 49.0 * (0.05 - 1 / z) / (0.05 - 0.025); };
  for (const double z : {20.0, 25.0, 30.0, 40.0})
    EXPECT_NEAR(to_fine(static_cast<float>(coarse_index(z))), fine_index(z), 1e-3) << z;
  EXPECT_FLOAT_EQ(to_fine(19.0f), 49.0f);
}

// A range swept at the image step: exactly the image sweep's planes that hold it.
TEST(CoarseToFineTest, PlaneSetsAtImageStepAreTheImagePlanesInsideTheRange) {
  const std::vector<PlaneSet> sets = {PlaneSet{{0, 0, -1}, 128}, PlaneSet{{0, 0.5, -1}, 64}};
  const DepthRange image{50, 200};
  const double step = (1.0 / 50 - 1.0 / 200) / 127;
  DepthRange snapped;
  const std::vector<PlaneSet> own = PlaneSetsAtImageStep(sets, image, {80, 120}, 32, 1, &snapped);
  // Image plane i at inverse depth 1/50 - i step: 80 m lies between planes 45 and 46, 120 m
  // between 78 and 79: planes 45..79.
  const int i0 = static_cast<int>(std::floor((1.0 / 50 - 1.0 / 80) / step));
  const int i1 = static_cast<int>(std::ceil((1.0 / 50 - 1.0 / 120) / step));
  ASSERT_EQ(own[0].num_planes, i1 - i0 + 1);
  EXPECT_NEAR(1 / snapped.min_depth, 1.0 / 50 - i0 * step, 1e-12);
  EXPECT_NEAR(1 / snapped.max_depth, 1.0 / 50 - i1 * step, 1e-12);
  EXPECT_LE(snapped.min_depth, 80);
  EXPECT_GE(snapped.max_depth, 120);
  EXPECT_EQ(own[1].num_planes, std::lround((i1 - i0) * 63.0 / 127) + 1);
  // Rounded up to a multiple: grown symmetrically, the same step.
  const std::vector<PlaneSet> whole16 =
      PlaneSetsAtImageStep(sets, image, {80, 120}, 32, 16, &snapped);
  EXPECT_EQ(whole16[0].num_planes % 16, 0);
  EXPECT_GE(whole16[0].num_planes, i1 - i0 + 1);
  EXPECT_EQ(whole16[1].num_planes % 16, 0);
  EXPECT_NEAR((1 / snapped.min_depth - 1 / snapped.max_depth) / (whole16[0].num_planes - 1), step,
              1e-12);
  EXPECT_LE(snapped.min_depth, 80);
  EXPECT_GE(snapped.max_depth, 120);
  // A narrow range grows to the minimum number of planes around it.
  const std::vector<PlaneSet> narrow =
      PlaneSetsAtImageStep(sets, image, {99.9, 100.1}, 32, 1, &snapped);
  EXPECT_EQ(narrow[0].num_planes, 32);
  EXPECT_NEAR((1 / snapped.min_depth - 1 / snapped.max_depth) / 31, step, 1e-12);
  EXPECT_LT(snapped.min_depth, 99.9);
  EXPECT_GT(snapped.max_depth, 100.1);
  // The image range itself, or a wider one, keeps all planes.
  EXPECT_EQ(PlaneSetsAtImageStep(sets, image, image, 32, 1, &snapped)[0].num_planes, 128);
  EXPECT_EQ(snapped.min_depth, 50);
  EXPECT_EQ(PlaneSetsAtImageStep(sets, image, {10, 1000}, 32, 1, &snapped)[0].num_planes, 128);
  EXPECT_EQ(snapped.max_depth, 1000);
  // Past the image range on the near side: still the image step.
  PlaneSetsAtImageStep(sets, image, {40, 60}, 32, 1, &snapped);
  EXPECT_LE(snapped.min_depth, 40);
  EXPECT_GE(snapped.max_depth, 60);
}

// Coarse passes: grown to the minimum size around their domains, clipped, overlapping ones merged.
TEST(CoarseToFineTest, CoarseDomainsGrowToTheMinimumSizeAndMerge) {
  // 400x300 image, coarse 200x150.
  const std::vector<CoarseDomain> one =
      PlanCoarseDomains({PixelRect{100, 100, 140, 120}}, 400, 300, 32);
  ASSERT_EQ(one.size(), 1u);
  EXPECT_EQ(one[0].rect, (PixelRect{44, 39, 76, 71}));  // centre (60, 55), 32 a side
  EXPECT_EQ(one[0].domains, std::vector<int>{0});
  // At the image corner the grown rect is shifted inside; larger than the image: the whole image.
  EXPECT_EQ(PlanCoarseDomains({PixelRect{0, 0, 10, 10}}, 400, 300, 32)[0].rect,
            (PixelRect{0, 0, 32, 32}));
  EXPECT_EQ(PlanCoarseDomains({PixelRect{0, 0, 10, 10}}, 40, 30, 32)[0].rect,
            (PixelRect{0, 0, 20, 15}));
  // Two neighbours whose grown rects overlap mostly merge (indices ascending); a far one stays.
  const std::vector<CoarseDomain> three = PlanCoarseDomains(
      {PixelRect{300, 200, 340, 240}, PixelRect{100, 100, 140, 120}, PixelRect{110, 104, 150, 124}},
      400, 300, 32);
  ASSERT_EQ(three.size(), 2u);
  EXPECT_EQ(three[0].domains, std::vector<int>{0});
  EXPECT_EQ(three[1].domains, (std::vector<int>{1, 2}));
  EXPECT_EQ(FineRect(PixelRect{44, 39, 76, 71}, 100, 100), (PixelRect{88, 78, 100, 100}));
  // Corners overlapping only: their bounding rect would match more pixels than the two, no merge.
  EXPECT_EQ(
      PlanCoarseDomains({PixelRect{0, 0, 80, 80}, PixelRect{76, 76, 156, 156}}, 400, 300, 0).size(),
      2u);
  // Passes that would match at least the whole coarse image: one pass over it.
  const std::vector<CoarseDomain> whole = PlanCoarseDomains(
      {PixelRect{0, 0, 220, 300}, PixelRect{190, 0, 400, 160}, PixelRect{190, 150, 400, 300}}, 400,
      300, 0);
  ASSERT_EQ(whole.size(), 1u);
  EXPECT_EQ(whole[0].rect, (PixelRect{0, 0, 200, 150}));
  EXPECT_EQ(whole[0].domains, (std::vector<int>{0, 1, 2}));
}

TEST(CoarseToFineTest, BandsSpanTheNeighbourhoodAndWidenWhereAmbiguous) {
  // Coarse 4x2 cells: a smooth left part (winners 10, 11), a step to 40 on the right, one
  // ambiguous cell. Fine planes = coarse index * 127 / 63 (one set of 128).
  const std::vector<PlaneSet> sets = {PlaneSet{{0, 0, -1}, 128}};
  ImageF32 index(4, 2), confidence(4, 2);
  const float winners[2][4] = {{10, 11, 40, 40}, {10, 10, 40, 40}};
  for (int y = 0; y < 2; ++y)
    for (int x = 0; x < 4; ++x) {
      index(x, y) = winners[y][x];
      confidence(x, y) = 0.5f;
    }
  confidence(3, 1) = 0.01f;
  const PixelRect crect{0, 0, 4, 2}, rect{0, 0, 8, 4};
  BandLimits limits;  // 16..64, 48 where ambiguous (below 0.1), margin 2
  PlaneBands bands;
  MakePlaneBands(index.view(), confidence.view(), crect, rect, CoarseToFineIndex(sets), limits, 128,
                 &bands);
  ASSERT_EQ(bands.first.size(), 32u);
  const auto at = [&](int x, int y) { return static_cast<std::size_t>(y) * 8 + x; };
  const float f10 = 10 * 127.0f / 63, f11 = 11 * 127.0f / 63, f40 = 40 * 127.0f / 63;
  // Cell (0, 0): neighbourhood 10..11 -> narrowest band around both.
  EXPECT_EQ(bands.count[at(0, 0)], 16);
  EXPECT_LE(bands.first[at(0, 0)], f10);
  EXPECT_GE(bands.first[at(0, 0)] + 16, f11 + 1);
  // Cell (1, 0) sees 10..40 (spread ~62 planes + margins > 64): the widest band, on its own 11.
  EXPECT_EQ(bands.count[at(2, 0)], 64);
  EXPECT_LE(bands.first[at(2, 0)], f11);
  EXPECT_GE(bands.first[at(2, 0)] + 64, f11 + 1);
  // The ambiguous cell (3, 1), in a smooth neighbourhood: the ambiguous width. Pixels of one cell
  // share its band.
  EXPECT_EQ(bands.count[at(6, 2)], 48);
  EXPECT_EQ(bands.first[at(7, 3)], bands.first[at(6, 2)]);
  EXPECT_LE(bands.first[at(6, 2)], f40);
  for (std::size_t i = 0; i < bands.first.size(); ++i) {
    EXPECT_EQ(bands.count[i] % 16, 0);
    EXPECT_LE(bands.first[i] + bands.count[i], 128);
  }
}

}  // namespace
}  // namespace skysweep::depth
