// Stage tests of the depth engine: hand examples for each stage and optimized == reference,
// bit-exact on odd sizes with padded strides, independent of the thread count.
#include <gtest/gtest.h>
#include <sys/mman.h>

#include <Eigen/Geometry>
#include <cmath>
#include <functional>
#include <limits>
#include <memory>
#include <random>
#include <vector>

#include "skysweep/core/camera.h"
#include "stages.h"

namespace skysweep::depth {

void CostRowsAvx2(const CostInput& in, const PixelRect& rect, int y0, int y1, std::uint8_t* cost);
void CostRowsAvx512(const CostInput& in, const PixelRect& rect, int y0, int y1, std::uint8_t* cost);

namespace {

ImageU8 RandomGray(int w, int h, int stride, std::uint32_t seed, int levels = 256) {
  ImageU8 img(w, h, 1, stride);
  std::mt19937 rng(seed);
  std::uniform_int_distribution<int> dist(0, levels - 1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      img(x, y) = static_cast<std::uint8_t>(dist(rng) * (255 / std::max(1, levels - 1)));
  return img;
}

TEST(CensusTest, HandExampleRasterIndexImage) {
  // 9x7 image with value = raster index: the centre (4, 3) has value 31; the 31 offsets before it
  // are smaller (bits 61..31 set), the 31 after are larger (bits 30..0 clear).
  ImageU8 img(9, 7);
  for (int y = 0; y < 7; ++y)
    for (int x = 0; x < 9; ++x) img(x, y) = static_cast<std::uint8_t>(y * 9 + x);
  Image<std::uint64_t> out(9, 7);
  CensusReference(img.view(), out.view());
  const std::uint64_t expected = ((std::uint64_t{1} << 31) - 1) << 31;
  EXPECT_EQ(out(4, 3), expected);
  // Corner (0, 0) with clamped border: every neighbour >= 0, none smaller.
  EXPECT_EQ(out(0, 0), 0u);
  // Constant image: all zero.
  ImageU8 flat(5, 4);
  flat.Fill(7);
  Image<std::uint64_t> o2(5, 4);
  CensusReference(flat.view(), o2.view());
  for (int y = 0; y < 4; ++y)
    for (int x = 0; x < 5; ++x) EXPECT_EQ(o2(x, y), 0u);
}

TEST(CensusTest, OptimizedMatchesReferenceOddSizesPaddedStrides) {
  for (auto [w, h] : {std::pair{37, 23}, std::pair{3, 2}, std::pair{101, 9}}) {
    const ImageU8 img = RandomGray(w, h, w + 5, 11 + w, 6);
    Image<std::uint64_t> ref(w, h, 1, w + 3), opt(w, h, 1, w + 7);
    CensusReference(img.view(), ref.view());
    for (int threads : {1, 2, 3}) {
      opt.Fill(0xDEADBEEF);
      Census(img.view(), opt.view(), threads);
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) ASSERT_EQ(opt(x, y), ref(x, y)) << x << "," << y << " " << w;
    }
  }
}

// Rect-limited and 2x-dilated Census: optimized == reference; dilation 2 compares the pixels two
// apart (checked against a direct evaluation of one descriptor).
TEST(CensusTest, DilatedAndRectLimitedMatchReference) {
  const int w = 41, h = 27;
  const ImageU8 img = RandomGray(w, h, w + 5, 99, 6);
  const PixelRect rect{3, 1, 38, 26};
  // Rects whose windows reach past both image borders, one border, and neither (dilation 1).
  for (const PixelRect& r : {rect, PixelRect{0, 0, 12, 27}, PixelRect{5, 2, 36, 20}}) {
    for (const int dilation : {1, 2}) {
      Image<std::uint64_t> ref(w, h, 1, w + 3), opt(w, h, 1, w + 7);
      CensusReference(img.view(), ref.view(), r, dilation);
      Census(img.view(), opt.view(), r, 2, dilation);
      for (int y = r.y0; y < r.y1; ++y)
        for (int x = r.x0; x < r.x1; ++x) ASSERT_EQ(opt(x, y), ref(x, y)) << x << "," << y;
    }
  }
  for (const int dilation : {1, 2}) {
    Image<std::uint64_t> ref(w, h, 1, w + 3), opt(w, h, 1, w + 7);
    ref.Fill(7);
    opt.Fill(7);
    CensusReference(img.view(), ref.view(), rect, dilation);
    for (int threads : {1, 2}) {
      Census(img.view(), opt.view(), rect, threads, dilation);
      for (int y = 0; y < h; ++y)
        for (int x = 0; x < w; ++x) ASSERT_EQ(opt(x, y), ref(x, y)) << x << "," << y;
    }
    EXPECT_EQ(ref(0, 0), 7u);  // outside the rect: untouched
    std::uint64_t bits = 0;
    const int x = 20, y = 13;
    for (int dy = -3; dy <= 3; ++dy)
      for (int dx = -4; dx <= 4; ++dx)
        if (dx || dy) bits = (bits << 1) | (img(x + dx * dilation, y + dy * dilation) < img(x, y));
    EXPECT_EQ(ref(x, y), bits) << dilation;
  }
}

TEST(WarpTest, HomographyMatchesCameraProjection) {
  const Matrix3d R = Eigen::AngleAxisd(0.1, Vector3d(0.2, 1, 0.1).normalized()).toRotationMatrix();
  const Camera ref = Camera::FromIntrinsics(300, 310, 160, 120, 320, 240);
  const Camera other =
      Camera::FromIntrinsics(290, 295, 150, 118, 300, 236, R, Vector3d(1.5, 0.2, -0.3));
  const Vector3d n = Vector3d(0.1, -0.2, -1).normalized();
  const double d = 12.0;
  const Matrix3d H = PlaneInducedHomography(ref, other, n, d);
  for (int y = 0; y < 240; y += 37) {
    for (int x = 0; x < 320; x += 41) {
      const Vector2d px(x + 0.5, y + 0.5);
      const double z = RayPlaneDepth(ref, px, n, d);
      ASSERT_GT(z, 0);
      const Vector3d X = ref.BackProject(px, z);
      EXPECT_NEAR(n.dot(ref.WorldToCamera(X)) + d, 0, 1e-9);
      const Vector2d proj = *other.Project(X);
      const Vector3d h = H * Vector3d(px.x(), px.y(), 1);
      EXPECT_NEAR(h.x() / h.z(), proj.x(), 1e-6);
      EXPECT_NEAR(h.y() / h.z(), proj.y(), 1e-6);
    }
  }
}

struct CostFixture {
  std::array<Image<std::uint64_t>, 5> census;
  WarpTable table;
  CostInput in;
  // shift_x / shift_y: pixels per plane the samples move along x / y (the epipolar direction).
  CostFixture(int w, int h, int planes, std::uint32_t seed, float shift_x = 0.4f,
              float shift_y = 0.0f) {
    std::mt19937_64 rng(seed);
    const int sizes[5][2] = {{w, h}, {w + 3, h - 1}, {w, h}, {w - 2, h + 1}, {w + 1, h}};
    for (int i = 0; i < 5; ++i) {
      census[i].Reset(sizes[i][0], sizes[i][1], 1, sizes[i][0] + 3);
      for (int y = 0; y < sizes[i][1]; ++y)
        for (int x = 0; x < sizes[i][0]; ++x)
          census[i](x, y) = rng() & ((std::uint64_t{1} << 62) - 1);
    }
    table.num_planes = planes;
    const int padded = (planes + 15) / 16 * 16;
    std::uniform_real_distribution<float> jitter(-0.02f, 0.02f);
    for (int v = 0; v < 4; ++v) {
      table.width[v] = sizes[v + 1][0];
      table.height[v] = sizes[v + 1][1];
      for (int k = 0; k < 9; ++k) table.h[v][k].resize(padded);
      for (int p = 0; p < padded; ++p) {
        const float side = (v < 2 ? -1.0f : 1.0f) * (v == 0 || v == 3 ? 2.0f : 1.0f) * p;
        const float hm[9] = {
            1 + jitter(rng),     jitter(rng),         shift_x * side,
            jitter(rng),         1 + jitter(rng),     shift_y * side + 0.3f * jitter(rng) * p,
            1e-4f * jitter(rng), 1e-4f * jitter(rng), 1};
        for (int k = 0; k < 9; ++k) table.h[v][k][p] = hm[k];
      }
    }
    in.ref_census = census[0].view();
    for (int v = 0; v < 4; ++v) in.census[v] = census[v + 1].view();
    in.warps = &table;
  }
};

// The optimized cost stage against the reference volume `ref` of `rect`: CostVolume on 1, 2 and 3
// threads, and each kernel this CPU runs (AVX-512 with nearest sampling only, as CostVolume
// dispatches). Output buffers start as 0xAB, so unwritten costs show.
void CheckOptimizedCost(const CostInput& in, const PixelRect& rect,
                        const std::vector<std::uint8_t>& ref, int planes) {
  std::vector<std::uint8_t> opt(ref.size());
  for (int threads : {1, 2, 3}) {
    std::fill(opt.begin(), opt.end(), 0xAB);
    CostVolume(in, rect, opt.data(), threads);
    ASSERT_EQ(opt, ref) << "planes " << planes << " threads " << threads;
  }
  if (SimdLevel() >= 1) {
    std::fill(opt.begin(), opt.end(), 0xAB);
    CostRowsAvx2(in, rect, rect.y0, rect.y1, opt.data());
    ASSERT_EQ(opt, ref) << "avx2 planes " << planes;
  }
  if (SimdLevel() >= 2 && !in.bilinear) {
    std::fill(opt.begin(), opt.end(), 0xAB);
    CostRowsAvx512(in, rect, rect.y0, rect.y1, opt.data());
    ASSERT_EQ(opt, ref) << "avx512 planes " << planes;
  }
}

TEST(CostTest, HandExampleSubsetRules) {
  // One 1x1 reference pixel, identity homographies, views with known Hamming distances.
  std::array<Image<std::uint64_t>, 5> c;
  for (auto& im : c) im.Reset(1, 1);
  c[0](0, 0) = 0;
  c[1](0, 0) = 0b111;      // ref-2: 3
  c[2](0, 0) = 0b1;        // ref-1: 1
  c[3](0, 0) = 0b11111;    // ref+1: 5
  c[4](0, 0) = 0b1111111;  // ref+2: 7
  WarpTable t;
  t.num_planes = 2;
  for (int v = 0; v < 4; ++v) {
    t.width[v] = t.height[v] = 1;
    for (int k = 0; k < 9; ++k) t.h[v][k].assign(16, (k == 0 || k == 4 || k == 8) ? 1.0f : 0.0f);
    // Plane 1 maps view 1 (ref-1) outside its image.
    t.h[v][2][1] = v == 1 ? 5.0f : 0.0f;
  }
  CostInput in;
  in.ref_census = c[0].view();
  for (int v = 0; v < 4; ++v) in.census[v] = c[v + 1].view();
  in.warps = &t;
  std::uint8_t out[2];
  CostVolumeReference(in, PixelRect{0, 0, 1, 1}, out);
  EXPECT_EQ(out[0], 4);   // min(1 + 3, 5 + 7)
  EXPECT_EQ(out[1], 12);  // left subset has only ref-2: 3 + 31 = 34 > right 5 + 7 = 12
  // Plane 1 also maps ref+2 outside: right = 5 + 31 = 36 > left 34.
  t.h[3][2][1] = 9.0f;
  CostVolumeReference(in, PixelRect{0, 0, 1, 1}, out);
  EXPECT_EQ(out[1], 3 + kMissingViewCost);
  // Everything outside -> kOutsideCost.
  for (int v = 0; v < 4; ++v) t.h[v][2][1] = -3.0f;
  CostVolumeReference(in, PixelRect{0, 0, 1, 1}, out);
  EXPECT_EQ(out[1], kOutsideCost);
}

TEST(CostTest, OptimizedMatchesReferenceOddSizes) {
  for (int planes : {37, 32, 5}) {
    CostFixture f(29, 17, planes, 5 + planes);
    const PixelRect rect{3, 2, 26, 15};
    const std::size_t n = static_cast<std::size_t>(rect.area()) * planes;
    std::vector<std::uint8_t> ref(n);
    CostVolumeReference(f.in, rect, ref.data());
    int missing = 0, outside = 0;
    for (auto c : ref) {
      ASSERT_LE(c, 124);
      outside += c == kOutsideCost;
    }
    (void)missing;
    EXPECT_GT(outside, 0);  // the fixture does create out-of-image samples
    ASSERT_NO_FATAL_FAILURE(CheckOptimizedCost(f.in, rect, ref, planes));
  }
}

// The AVX-512 kernel fetches the 16 samples of a block from a window of 16 consecutive
// descriptors where they fit (nearly horizontal epipolar lines) and gathers them otherwise
// (steep lines, long steps, blocks at the end of the descriptor array): every case against the
// reference.
TEST(CostTest, OptimizedMatchesReferenceAlongAnyEpipolarDirection) {
  const float shifts[][2] = {{0.05f, 0.0f}, {0.4f, 0.0f}, {1.3f, 0.0f},
                             {0.0f, 0.7f},  {0.3f, 0.3f}, {0.9f, 0.05f}};
  for (const auto& s : shifts) {
    CostFixture f(61, 23, 48, 11, s[0], s[1]);
    const PixelRect rect{0, 0, 61, 23};
    std::vector<std::uint8_t> ref(static_cast<std::size_t>(rect.area()) * 48);
    CostVolumeReference(f.in, rect, ref.data());
    ASSERT_NO_FATAL_FAILURE(CheckOptimizedCost(f.in, rect, ref, 48))
        << "shift " << s[0] << ", " << s[1];
  }
}

TEST(CostTest, BilinearOptimizedMatchesReferenceOddSizes) {
  for (int planes : {37, 32, 5}) {
    CostFixture f(29, 17, planes, 5 + planes);
    f.in.bilinear = true;
    const PixelRect rect{3, 2, 26, 15};
    const std::size_t n = static_cast<std::size_t>(rect.area()) * planes;
    std::vector<std::uint8_t> ref(n), nearest(n);
    CostVolumeReference(f.in, rect, ref.data());
    f.in.bilinear = false;
    CostVolumeReference(f.in, rect, nearest.data());
    f.in.bilinear = true;
    EXPECT_NE(ref, nearest);
    for (auto c : ref) ASSERT_LE(c, 124);
    ASSERT_NO_FATAL_FAILURE(CheckOptimizedCost(f.in, rect, ref, planes));
  }
}

TEST(CostTest, BilinearHandExample) {
  // A 2x1 view whose descriptors differ from the reference in 0 and 10 bits; the identity
  // homography shifted by dx maps reference pixel 0 (centre 0.5) to u = 0.5 + dx.
  std::array<Image<std::uint64_t>, 5> c;
  c[0].Reset(1, 1);
  c[0](0, 0) = 0;
  for (int v = 1; v < 5; ++v) {
    c[v].Reset(2, 1);
    c[v](0, 0) = 0;
    c[v](1, 0) = 0x3FF;
  }
  WarpTable t;
  t.num_planes = 3;
  const float dx[3] = {0.0f, 0.5f, 1.25f};
  for (int v = 0; v < 4; ++v) {
    t.width[v] = 2;
    t.height[v] = 1;
    for (int k = 0; k < 9; ++k) t.h[v][k].assign(16, (k == 0 || k == 4 || k == 8) ? 1.0f : 0.0f);
    for (int p = 0; p < 3; ++p) t.h[v][2][p] = dx[p];
  }
  CostInput in;
  in.ref_census = c[0].view();
  for (int v = 0; v < 4; ++v) in.census[v] = c[v + 1].view();
  in.warps = &t;
  in.bilinear = true;
  std::uint8_t out[3];
  CostVolumeReference(in, PixelRect{0, 0, 1, 1}, out);
  EXPECT_EQ(out[0], 0);   // on pixel 0's centre
  EXPECT_EQ(out[1], 10);  // halfway: 2 views x 5 bits
  EXPECT_EQ(out[2], 20);  // beyond the last centre: clamped to pixel 1, 2 x 10
}

// Matching views whose descriptors span more than 2^31 elements (a 512 MiB row stride, 40 rows:
// 20 GiB of address space reserved without backing; only the touched pages are allocated). The
// SIMD gathers must index in 64 bits like the scalar reference.
TEST(CostTest, OptimizedMatchesReferenceAbove2To31CensusElements) {
  constexpr int kW = 12, kH = 40;
  constexpr std::ptrdiff_t kStride = std::ptrdiff_t{1} << 26;
  const std::size_t bytes = static_cast<std::size_t>(kStride) * kH * sizeof(std::uint64_t);
  void* mem = mmap(nullptr, bytes, PROT_READ | PROT_WRITE,
                   MAP_PRIVATE | MAP_ANONYMOUS | MAP_NORESERVE, -1, 0);
  if (mem == MAP_FAILED) GTEST_SKIP() << "cannot reserve " << bytes << " bytes of address space";
  std::unique_ptr<void, std::function<void(void*)>> unmap(mem,
                                                          [bytes](void* p) { munmap(p, bytes); });
  ASSERT_GT(static_cast<std::ptrdiff_t>(kH - 1) * kStride, std::ptrdiff_t{1} << 31);
  CostFixture f(kW, kH, 32, 77);
  std::mt19937_64 rng(3);
  ImageView<std::uint64_t> big(static_cast<std::uint64_t*>(mem), kW, kH, 1, kStride);
  for (int y = 0; y < kH; ++y)
    for (int x = 0; x < kW; ++x) big(x, y) = rng() & ((std::uint64_t{1} << 62) - 1);
  for (int v = 0; v < 4; ++v) {
    f.table.width[v] = kW;
    f.table.height[v] = kH;
    f.in.census[v] = big;
  }
  const PixelRect rect{0, 0, kW, kH};
  const std::size_t n = static_cast<std::size_t>(rect.area()) * 32;
  std::vector<std::uint8_t> ref(n), opt(n);
  CostVolumeReference(f.in, rect, ref.data());
  int far_rows = 0;  // pixels of rows whose descriptors lie beyond element 2^31
  for (int y = 33; y < kH; ++y)
    for (int x = 0; x < kW; ++x)
      far_rows += ref[(static_cast<std::size_t>(y) * kW + x) * 32] < kOutsideCost;
  EXPECT_GT(far_rows, 0);
  if (SimdLevel() >= 1) {
    std::fill(opt.begin(), opt.end(), 0xAB);
    CostRowsAvx2(f.in, rect, rect.y0, rect.y1, opt.data());
    EXPECT_EQ(opt, ref) << "avx2";
  }
  if (SimdLevel() >= 2) {
    std::fill(opt.begin(), opt.end(), 0xAB);
    CostRowsAvx512(f.in, rect, rect.y0, rect.y1, opt.data());
    EXPECT_EQ(opt, ref) << "avx512";
  }
}

// Brute force of one path: E(k, d) = min over label sequences ending in d of costs + penalties;
// the normalised L of the recursion is E minus the accumulated minima of earlier pixels.
std::vector<std::vector<int>> BruteForcePath(const std::vector<std::vector<int>>& c,
                                             const std::vector<int>& p2, int p1) {
  const int n = static_cast<int>(c.size()), D = static_cast<int>(c[0].size());
  std::vector<std::vector<int>> E(n, std::vector<int>(D, 1 << 30));
  int total = 1;
  for (int i = 0; i < n; ++i) total *= D;
  for (int code = 0; code < total; ++code) {
    std::vector<int> l(n);
    int cc = code;
    for (int i = 0; i < n; ++i) {
      l[i] = cc % D;
      cc /= D;
    }
    int e = 0;
    for (int k = 0; k < n; ++k) {
      e += c[k][l[k]];
      if (k > 0) {
        const int jump = std::abs(l[k] - l[k - 1]);
        e += jump == 0 ? 0 : (jump == 1 ? p1 : p2[k]);
      }
      // Prefix sequences are enumerated too (every code's prefix is some sequence).
      E[k][l[k]] = std::min(E[k][l[k]], e);
    }
  }
  std::vector<std::vector<int>> L(n, std::vector<int>(D));
  int acc = 0;
  for (int k = 0; k < n; ++k) {
    int m = 1 << 30;
    for (int d = 0; d < D; ++d) {
      L[k][d] = E[k][d] - acc;
      m = std::min(m, L[k][d]);
    }
    acc += m;
  }
  return L;
}

TEST(SgmTest, OneRowMatchesBruteForce) {
  // A 1-row image: the 6 paths with a vertical component start at every pixel (L = C), the two
  // horizontal paths are checked against brute force over all label sequences.
  const int w = 5, D = 4, p1 = 3, p2 = 11;
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> dist(0, 40);
  std::vector<std::uint8_t> cost(w * D);
  for (auto& c : cost) c = static_cast<std::uint8_t>(dist(rng));
  std::vector<std::uint8_t> mask = {0, 0, 1, 0, 0};  // pixel 2 on a line: P2 := P1
  std::vector<std::uint16_t> sum(w * D);
  SgmReference(cost.data(), w, 1, D, mask.data(), SgmParams{p1, p2}, sum.data());
  std::vector<std::vector<int>> lr(w, std::vector<int>(D)), rl(w, std::vector<int>(D));
  std::vector<int> p2_lr(w), p2_rl(w);
  for (int x = 0; x < w; ++x) {
    for (int d = 0; d < D; ++d) {
      lr[x][d] = cost[x * D + d];
      rl[w - 1 - x][d] = cost[x * D + d];
    }
    p2_lr[x] = mask[x] ? p1 : p2;
    p2_rl[w - 1 - x] = mask[x] ? p1 : p2;
  }
  const auto L1 = BruteForcePath(lr, p2_lr, p1);
  const auto L2 = BruteForcePath(rl, p2_rl, p1);
  for (int x = 0; x < w; ++x) {
    for (int d = 0; d < D; ++d) {
      EXPECT_EQ(sum[x * D + d], 6 * cost[x * D + d] + L1[x][d] + L2[w - 1 - x][d])
          << "x=" << x << " d=" << d;
    }
  }
}

TEST(SgmTest, OptimizedMatchesReferenceAndThreadCount) {
  // 32 / 64: AVX-512 kernel (where available), 16 / 48: AVX2 kernel, 20: reference fallback.
  for (auto [w, h, D] : {std::tuple{13, 7, 32}, std::tuple{1, 5, 16}, std::tuple{9, 1, 48},
                         std::tuple{6, 4, 20}, std::tuple{11, 6, 64}}) {
    std::mt19937 rng(w * 100 + h);
    std::uniform_int_distribution<int> dist(0, 124), bit(0, 4);
    std::vector<std::uint8_t> cost(w * h * D), mask(w * h);
    for (auto& c : cost) c = static_cast<std::uint8_t>(dist(rng));
    for (auto& m : mask) m = bit(rng) == 0;
    const SgmParams params{10, 100};
    std::vector<std::uint16_t> ref(w * h * D), opt(w * h * D);
    SgmReference(cost.data(), w, h, D, mask.data(), params, ref.data());
    SgmScratch scratch;
    for (int threads : {1, 2, 4}) {
      std::fill(opt.begin(), opt.end(), 7);
      Sgm(cost.data(), w, h, D, mask.data(), params, opt.data(), &scratch, threads);
      ASSERT_EQ(opt, ref) << w << "x" << h << "x" << D << " threads " << threads;
    }
    Sgm(cost.data(), w, h, D, nullptr, params, opt.data(), &scratch, 2);
    SgmReference(cost.data(), w, h, D, nullptr, params, ref.data());
    ASSERT_EQ(opt, ref);
  }
}

TEST(WtaTest, ParabolaRefinementAndConfidence) {
  const int D = 16;
  std::vector<std::uint16_t> s(D);
  for (int d = 0; d < D; ++d)
    s[d] = static_cast<std::uint16_t>(std::lround(40.0 * (d - 6.3) * (d - 6.3)) + 100);
  std::vector<std::uint8_t> refinable(D, 1);
  refinable[0] = refinable[D - 1] = 0;
  ImageF32 idx(1, 1), conf(1, 1);
  WtaReference(s.data(), 1, 1, D, refinable.data(), true, idx.view(), conf.view());
  EXPECT_NEAR(idx(0, 0), 6.3f, 0.03f);
  // Second best at distance >= 2 from the winner (6): d = 8 or 4.
  const float s1 = s[6], s2 = std::min(s[4], s[8]);
  EXPECT_FLOAT_EQ(conf(0, 0), (s2 - s1) / s2);
  WtaReference(s.data(), 1, 1, D, refinable.data(), false, idx.view(), conf.view());
  EXPECT_EQ(idx(0, 0), 6.0f);
  // Tie -> lowest index; a winner at the border is not refined.
  std::vector<std::uint16_t> t(D, 50);
  t[0] = 10;
  t[9] = 10;
  WtaReference(t.data(), 1, 1, D, refinable.data(), true, idx.view(), conf.view());
  EXPECT_EQ(idx(0, 0), 0.0f);
  EXPECT_EQ(conf(0, 0), 0.0f);  // the competitor at 9 is as good
  // Plateau of equal minima [5, 7] -> its centre 6; S2 excludes [4, 8].
  std::vector<std::uint16_t> p(D, 90);
  p[5] = p[6] = p[7] = 20;
  p[4] = p[8] = 25;
  p[12] = 60;
  WtaReference(p.data(), 1, 1, D, refinable.data(), true, idx.view(), conf.view());
  EXPECT_EQ(idx(0, 0), 6.0f);
  EXPECT_FLOAT_EQ(conf(0, 0), (60.0f - 20.0f) / 60.0f);
  // Plateau of two -> the first, refined by +0.5 to the middle.
  p[7] = 25;
  WtaReference(p.data(), 1, 1, D, refinable.data(), true, idx.view(), conf.view());
  EXPECT_FLOAT_EQ(idx(0, 0), 5.5f);
}

TEST(WtaTest, OptimizedMatchesReference) {
  for (auto [w, h, D] : {std::tuple{11, 5, 32}, std::tuple{3, 7, 21}}) {
    std::mt19937 rng(w + h + D);
    std::uniform_int_distribution<int> dist(0, 3000);
    std::vector<std::uint16_t> s(w * h * D);
    for (auto& v : s) v = static_cast<std::uint16_t>(dist(rng) / 50 * 50);  // many ties
    std::vector<std::uint8_t> refinable(D, 1);
    refinable[0] = refinable[D - 1] = 0;
    refinable[D / 2] = 0;
    ImageF32 i1(w, h, 1, w + 3), c1(w, h, 1, w + 2), i2(w, h, 1, w + 1), c2(w, h);
    WtaReference(s.data(), w, h, D, refinable.data(), true, i1.view(), c1.view());
    for (int threads : {1, 3}) {
      Wta(s.data(), w, h, D, refinable.data(), true, i2.view(), c2.view(), threads);
      for (int y = 0; y < h; ++y) {
        for (int x = 0; x < w; ++x) {
          ASSERT_EQ(i1(x, y), i2(x, y));
          ASSERT_EQ(c1(x, y), c2(x, y));
        }
      }
    }
  }
}

TEST(MedianTest, HandExampleAndOptimized) {
  ImageF32 in(3, 3), out(3, 3), out2(3, 3);
  const float v[9] = {1, 2, 3, 0, 9, 4, 8, 7, 0};  // two invalid pixels
  for (int i = 0; i < 9; ++i) in(i % 3, i / 3) = v[i];
  Median3x3Reference(in.view(), out.view());
  EXPECT_EQ(out(1, 1), 4.0f);  // valid {1,2,3,9,4,8,7} -> median 4
  EXPECT_EQ(out(0, 1), 0.0f);  // invalid stays invalid
  EXPECT_EQ(out(0, 0), 2.0f);  // {1, 2, 9} (the 0 excluded) -> 2
  EXPECT_EQ(out(2, 2), 0.0f);
  EXPECT_EQ(out(1, 2), 7.0f);  // {9, 4, 8, 7} -> lower middle 7
  std::mt19937 rng(1);
  std::uniform_real_distribution<float> dist(-1, 10);
  ImageF32 big(31, 17, 1, 35), r(31, 17), o(31, 17, 1, 33);
  for (int y = 0; y < 17; ++y)
    for (int x = 0; x < 31; ++x) big(x, y) = y < 8 ? dist(rng) + 2.0f : std::max(0.0f, dist(rng));
  // An invalid region (outside the RoIs of a selective map) with one valid pixel in it: blocks
  // of eight invalid centres next to valid neighbours.
  for (int y = 11; y < 17; ++y)
    for (int x = 2; x < 27; ++x) big(x, y) = 0.0f;
  big(14, 14) = 5.0f;
  big(20, 3) = std::numeric_limits<float>::quiet_NaN();
  big(5, 2) = std::numeric_limits<float>::infinity();
  Median3x3Reference(big.view(), r.view());
  for (int threads : {1, 2}) {
    Median3x3(big.view(), o.view(), threads);
    for (int y = 0; y < 17; ++y)
      for (int x = 0; x < 31; ++x) ASSERT_EQ(o(x, y), r(x, y));
  }
  (void)out2;
}

}  // namespace
}  // namespace skysweep::depth
