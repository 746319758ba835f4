// Gray conversion, resizing and Census of the sweep's images (preprocess.h).
#include "preprocess.h"

#include <gtest/gtest.h>

#include "stages.h"

namespace skysweep::depth {
namespace {

ImageU8 Pattern(int w, int h, int channels) {
  ImageU8 im(w, h, channels, w * channels + 5);  // padded stride
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < channels; ++c)
        im(x, y, c) = static_cast<std::uint8_t>((x * 7 + y * 13 + c * 50) % 256);
  return im;
}

TEST(PreprocessTest, GrayOfRgbUsesTheStandardWeights) {
  const ImageU8 rgb = Pattern(9, 7, 3);
  ImageU8 gray;
  ToGrayResized(rgb.view(), 9, 7, &gray);
  ASSERT_EQ(gray.width(), 9);
  ASSERT_EQ(gray.height(), 7);
  for (int y = 0; y < 7; ++y) {
    for (int x = 0; x < 9; ++x) {
      const double g = 0.299 * rgb(x, y, 0) + 0.587 * rgb(x, y, 1) + 0.114 * rgb(x, y, 2);
      EXPECT_NEAR(gray(x, y), g, 1.0) << x << " " << y;
    }
  }
}

TEST(PreprocessTest, GrayIsCopiedAndAveragedWhenHalved) {
  const ImageU8 g = Pattern(10, 6, 1);
  ImageU8 same, half;
  ToGrayResized(g.view(), 10, 6, &same);
  for (int y = 0; y < 6; ++y)
    for (int x = 0; x < 10; ++x) EXPECT_EQ(same(x, y), g(x, y));
  ToGrayResized(g.view(), 5, 3, &half);
  for (int y = 0; y < 3; ++y) {
    for (int x = 0; x < 5; ++x) {
      const double mean =
          (g(2 * x, 2 * y) + g(2 * x + 1, 2 * y) + g(2 * x, 2 * y + 1) + g(2 * x + 1, 2 * y + 1)) /
          4.0;
      EXPECT_NEAR(half(x, y), mean, 0.51) << x << " " << y;
    }
  }
}

TEST(PreprocessTest, CensusWithoutPrefilterIsTheCensusOfTheGrayImage) {
  ImageU8 g(13, 11);
  for (int y = 0; y < 11; ++y)
    for (int x = 0; x < 13; ++x) g(x, y) = static_cast<std::uint8_t>((x * 37 + y * y * 11) % 251);
  Image<std::uint64_t> expected(13, 11), census, census_simd;
  CensusReference(g.view(), expected.view());
  ImageU8 smoothed;
  CensusOfGray(g, 0.0, false, &smoothed, &census);
  EXPECT_TRUE(smoothed.empty());  // not used without a pre-filter
  for (int y = 0; y < 11; ++y)
    for (int x = 0; x < 13; ++x) EXPECT_EQ(census(x, y), expected(x, y));
  // With a pre-filter the optimized and the reference kernel agree bit for bit.
  CensusOfGray(g, 0.8, false, &smoothed, &census);
  CensusOfGray(g, 0.8, true, &smoothed, &census_simd);
  EXPECT_FALSE(smoothed.empty());
  int differ_from_unfiltered = 0;
  for (int y = 0; y < 11; ++y) {
    for (int x = 0; x < 13; ++x) {
      EXPECT_EQ(census(x, y), census_simd(x, y));
      differ_from_unfiltered += census(x, y) != expected(x, y);
    }
  }
  EXPECT_GT(differ_from_unfiltered, 0);
}

// Footprint Census: inside each rect the descriptors equal the whole-image ones bit for bit,
// with and without the pre-filter, for rects at the border, inside and overlapping.
TEST(PreprocessTest, CensusInRectsEqualsTheWholeImageCensusInsideThem) {
  ImageU8 g(61, 37);
  for (int y = 0; y < 37; ++y)
    for (int x = 0; x < 61; ++x)
      g(x, y) = static_cast<std::uint8_t>((x * 37 + y * y * 11 + x * y * 3) % 251);
  const std::vector<PixelRect> rects = {
      {0, 0, 9, 5}, {20, 10, 41, 23}, {35, 20, 61, 37}, {50, 0, 61, 2}};
  for (const double sigma : {0.0, 0.8, 1.7}) {
    for (const bool simd : {false, true}) {
      Image<std::uint64_t> whole, part;
      ImageU8 s1, s2;
      CensusOfGray(g, sigma, simd, &s1, &whole);
      CensusOfGrayInRects(g, sigma, simd, rects, &s2, &part);
      for (const PixelRect& r : rects)
        for (int y = r.y0; y < r.y1; ++y)
          for (int x = r.x0; x < r.x1; ++x)
            ASSERT_EQ(part(x, y), whole(x, y)) << sigma << " " << simd << " " << x << " " << y;
    }
  }
}

}  // namespace
}  // namespace skysweep::depth
