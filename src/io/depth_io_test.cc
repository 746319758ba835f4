#include "skysweep/io/depth_io.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>

#include "skysweep/io/image_io.h"
#include "test_util.h"

namespace skysweep {
namespace {

namespace fs = std::filesystem;
using ::skysweep::testing::InputErrorOf;
using ::skysweep::testing::ReadWholeFile;
using ::skysweep::testing::TempDir;
using ::skysweep::testing::WriteTextFile;
using ::testing::HasSubstr;

ImageF32 Ramp(int w, int h) {
  ImageF32 d(w, h, 1);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) d(x, y) = (x + y) % 5 == 0 ? 0.0f : 10.0f + 0.37f * x + 1.13f * y;
  return d;
}

TEST(DepthIoTest, PfmRoundTripIsExactAndBottomUp) {
  TempDir tmp;
  ImageF32 d = Ramp(37, 23);
  d(1, 1) = std::numeric_limits<float>::quiet_NaN();
  d(2, 1) = std::numeric_limits<float>::infinity();
  WritePfm(tmp / "d.pfm", d);
  const ImageF32 r = ReadPfm(tmp / "d.pfm");
  ASSERT_EQ(r.width(), 37);
  ASSERT_EQ(r.height(), 23);
  for (int y = 0; y < 23; ++y)
    for (int x = 0; x < 37; ++x) {
      const float expected = std::isfinite(d(x, y)) ? d(x, y) : 0.0f;
      ASSERT_EQ(r(x, y), expected) << x << "," << y;
    }
  // Header and storage order: the first stored float is the bottom-left pixel.
  const std::string bytes = ReadWholeFile(tmp / "d.pfm");
  const std::string header = "Pf\n37 23\n-1.0\n";
  ASSERT_EQ(bytes.substr(0, header.size()), header);
  ASSERT_EQ(bytes.size(), header.size() + 37 * 23 * 4);
  float first;
  std::memcpy(&first, bytes.data() + header.size(), 4);
  EXPECT_EQ(first, d(0, 22));
}

TEST(DepthIoTest, PfmReadsBigEndian) {
  TempDir tmp;
  // 2x2, scale +1 => big-endian; rows bottom-to-top: bottom row (1.5, 2), top row (0, 4).
  std::string data = "Pf\n2 2\n1.0\n";
  for (float v : {1.5f, 2.0f, 0.0f, 4.0f}) {
    std::uint32_t u;
    std::memcpy(&u, &v, 4);
    for (int s = 24; s >= 0; s -= 8) data.push_back(static_cast<char>((u >> s) & 0xFF));
  }
  WriteTextFile(tmp / "be.pfm", data);
  const ImageF32 r = ReadPfm(tmp / "be.pfm");
  EXPECT_EQ(r(0, 1), 1.5f);
  EXPECT_EQ(r(1, 1), 2.0f);
  EXPECT_EQ(r(0, 0), 0.0f);
  EXPECT_EQ(r(1, 0), 4.0f);
}

TEST(DepthIoTest, PfmErrors) {
  TempDir tmp;
  EXPECT_THAT(InputErrorOf([&] { ReadPfm(tmp / "none.pfm"); }), HasSubstr("none.pfm"));
  WritePfm(tmp / "d.pfm", Ramp(8, 6));
  const std::string bytes = ReadWholeFile(tmp / "d.pfm");
  WriteTextFile(tmp / "cut.pfm", bytes.substr(0, bytes.size() - 5));
  const std::string msg = InputErrorOf([&] { ReadPfm(tmp / "cut.pfm"); });
  EXPECT_THAT(msg, HasSubstr("cut.pfm: truncated PFM"));
  EXPECT_THAT(msg, HasSubstr("187 of 192"));
  WriteTextFile(tmp / "p6.pfm", "P6\n2 2\n255\nxxxxxxxxxxxx");
  EXPECT_THAT(InputErrorOf([&] { ReadPfm(tmp / "p6.pfm"); }), HasSubstr("not a PFM"));
  WriteTextFile(tmp / "rgb.pfm", "PF\n1 1\n-1.0\nxxxxxxxxxxxx");
  EXPECT_THAT(InputErrorOf([&] { ReadPfm(tmp / "rgb.pfm"); }), HasSubstr("colour PFM"));
  // A huge header on a tiny file fails on the size check, before any allocation.
  WriteTextFile(tmp / "huge.pfm", "Pf\n1000000 1000000\n-1.0\nxxxxxxxx");
  EXPECT_THAT(InputErrorOf([&] { ReadPfm(tmp / "huge.pfm"); }), HasSubstr("truncated PFM: 8 of"));
  WriteTextFile(tmp / "hdr.pfm", "Pf\n-3 2\n-1.0\n");
  EXPECT_THAT(InputErrorOf([&] { ReadPfm(tmp / "hdr.pfm"); }), HasSubstr("bad PFM header"));
  WriteTextFile(tmp / "scale.pfm", "Pf\n1 1\n0\nxxxx");
  EXPECT_THAT(InputErrorOf([&] { ReadPfm(tmp / "scale.pfm"); }), HasSubstr("scale"));
}

TEST(DepthIoTest, Png16RoundTripWithinHalfAUnit) {
  TempDir tmp;
  ImageF32 d = Ramp(31, 17);
  d(3, 3) = 1000.0f;  // clamps to 65535 * scale
  d(4, 3) = -2.0f;    // negative = invalid
  d(5, 3) = 0.0004f;  // valid but below half a unit: stored as one unit, not as invalid
  const double scale = 0.01;
  WriteDepthPng16(tmp / "d.png", d, scale);
  const ImageF32 r = ReadDepthPng16(tmp / "d.png", scale);
  for (int y = 0; y < 17; ++y)
    for (int x = 0; x < 31; ++x) {
      if (y == 3 && x >= 3 && x <= 5) continue;
      if (d(x, y) == 0) {
        ASSERT_EQ(r(x, y), 0.0f);
      } else {
        ASSERT_NEAR(r(x, y), d(x, y), scale / 2 + 1e-5) << x << "," << y;
      }
    }
  EXPECT_NEAR(r(3, 3), 655.35f, 1e-3);
  EXPECT_EQ(r(4, 3), 0.0f);
  EXPECT_NEAR(r(5, 3), 0.01f, 1e-6);
  // Default scale: millimetres.
  WriteDepthPng16(tmp / "mm.png", d);
  EXPECT_NEAR(ReadDepthPng16(tmp / "mm.png")(1, 0), d(1, 0), 0.0005 + 1e-6);
}

TEST(DepthIoTest, Png16Errors) {
  TempDir tmp;
  ImageU8 eight(4, 4, 1);
  WriteImage(tmp / "8.png", eight);
  EXPECT_THAT(InputErrorOf([&] { ReadDepthPng16(tmp / "8.png"); }), HasSubstr("16-bit"));
  WriteTextFile(tmp / "junk.png", "junk");
  EXPECT_THAT(InputErrorOf([&] { ReadDepthPng16(tmp / "junk.png"); }), HasSubstr("cannot decode"));
  EXPECT_THAT(InputErrorOf([&] { WriteDepthPng16(tmp / "s.png", Ramp(3, 3), 0.0); }),
              HasSubstr("scale"));
  EXPECT_FALSE(fs::exists(tmp.path() / "s.png"));
}

TEST(DepthIoTest, TiffRoundTripIsExact) {
  TempDir tmp;
  ImageF32 d = Ramp(29, 13);
  d(0, 1) = std::numeric_limits<float>::quiet_NaN();
  WriteDepthTiff(tmp / "d.tif", d);
  const ImageF32 r = ReadDepthTiff(tmp / "d.tif");
  ASSERT_EQ(r.width(), 29);
  ASSERT_EQ(r.height(), 13);
  for (int y = 0; y < 13; ++y)
    for (int x = 0; x < 29; ++x) ASSERT_EQ(r(x, y), std::isfinite(d(x, y)) ? d(x, y) : 0.0f);
  ImageU8 eight(4, 4, 1);
  WriteImage(tmp / "8.tif", eight);
  EXPECT_THAT(InputErrorOf([&] { ReadDepthTiff(tmp / "8.tif"); }), HasSubstr("32-bit float"));
}

TEST(DepthIoTest, ColorizeRedNearBlueFarInvalidBlack) {
  ImageF32 d(101, 1, 1);
  for (int x = 0; x < 100; ++x) d(x, 0) = 10.0f + x;  // 10 .. 109 m
  d(100, 0) = 0.0f;
  double lo = 0, hi = 0;
  DepthColorRange range;
  range.min_depth = 10.0;
  range.max_depth = 109.0;
  const ImageU8 c = ColorizeDepth(d, range, &lo, &hi);
  EXPECT_EQ(lo, 10.0);
  EXPECT_EQ(hi, 109.0);
  ASSERT_EQ(c.channels(), 3);
  auto px = [&](int x, int ch) { return int(c(x, 0, ch)); };
  EXPECT_EQ(px(0, 0), 255);  // near: pure red
  EXPECT_EQ(px(0, 1), 0);
  EXPECT_EQ(px(0, 2), 0);
  EXPECT_EQ(px(99, 2), 255);  // far: pure blue
  EXPECT_EQ(px(99, 0), 0);
  EXPECT_GT(px(50, 1), 200);                           // middle: green
  EXPECT_EQ(px(100, 0) + px(100, 1) + px(100, 2), 0);  // invalid: black
  // Hue moves monotonically from red to blue: (blue - red) never decreases with depth.
  for (int x = 1; x < 100; ++x) EXPECT_GE(px(x, 2) - px(x, 0), px(x - 1, 2) - px(x - 1, 0)) << x;
  // Percentile range: 0 and 100 percentiles are the extreme valid depths.
  DepthColorRange pr;
  pr.low_percentile = 0;
  pr.high_percentile = 100;
  ColorizeDepth(d, pr, &lo, &hi);
  EXPECT_DOUBLE_EQ(lo, 10.0);
  EXPECT_DOUBLE_EQ(hi, 109.0);
  ColorizeDepth(d, DepthColorRange{}, &lo, &hi);  // 2 / 98 %
  EXPECT_NEAR(lo, 10.0 + 0.02 * 99, 1e-4);
  EXPECT_NEAR(hi, 10.0 + 0.98 * 99, 1e-4);
  // No valid pixel: all black, no error.
  const ImageU8 black = ColorizeDepth(ImageF32(3, 2, 1));
  for (int x = 0; x < 3; ++x) EXPECT_EQ(black(x, 1, 0) + black(x, 1, 2), 0);
  DepthColorRange bad;
  bad.min_depth = 5.0;
  bad.max_depth = 5.0;
  EXPECT_THAT(InputErrorOf([&] { ColorizeDepth(d, bad); }), HasSubstr("empty"));
}

TEST(DepthIoTest, WriteColorizedDepthPng) {
  TempDir tmp;
  WriteColorizedDepth(tmp / "c.png", Ramp(16, 8));
  const ImageU8 back = ReadImageRgb(tmp / "c.png");
  EXPECT_EQ(back.width(), 16);
  EXPECT_EQ(back(0, 0, 0) + back(0, 0, 1) + back(0, 0, 2), 0);  // (0,0) is invalid
}

}  // namespace
}  // namespace skysweep
