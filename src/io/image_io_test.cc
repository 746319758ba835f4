#include "skysweep/io/image_io.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "opencv_image.h"
#include "test_util.h"

namespace skysweep {
namespace {

namespace fs = std::filesystem;
using ::skysweep::testing::CountEntries;
using ::skysweep::testing::InputErrorOf;
using ::skysweep::testing::ReadWholeFile;
using ::skysweep::testing::TempDir;
using ::skysweep::testing::WriteTextFile;
using ::testing::HasSubstr;

ImageU8 Pattern(int w, int h, int channels, std::ptrdiff_t stride = 0) {
  ImageU8 img(w, h, channels, stride);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      for (int c = 0; c < channels; ++c)
        img(x, y, c) = static_cast<std::uint8_t>(x * 7 + y * 13 + c * 50);
  return img;
}

void ExpectEqual(const ImageU8& a, const ImageU8& b) {
  ASSERT_EQ(a.width(), b.width());
  ASSERT_EQ(a.height(), b.height());
  ASSERT_EQ(a.channels(), b.channels());
  for (int y = 0; y < a.height(); ++y)
    for (int x = 0; x < a.width(); ++x)
      for (int c = 0; c < a.channels(); ++c)
        ASSERT_EQ(a(x, y, c), b(x, y, c)) << x << "," << y << "," << c;
}

TEST(ImageIoTest, RgbRoundTripKeepsChannelOrder) {
  TempDir tmp;
  const ImageU8 img = Pattern(37, 23, 3, /*stride=*/37 * 3 + 5);  // padded rows
  WriteImage(tmp / "a.png", img);
  ExpectEqual(Pattern(37, 23, 3), ReadImageRgb(tmp / "a.png"));
  // OpenCV stores B,G,R: the file's first channel in cv order is our blue.
  const cv::Mat bgr = cv::imread(tmp / "a.png", cv::IMREAD_COLOR);
  EXPECT_EQ(bgr.at<cv::Vec3b>(4, 5)[2], img(5, 4, 0));
  EXPECT_EQ(bgr.at<cv::Vec3b>(4, 5)[0], img(5, 4, 2));
}

// Each output pixel of a reduced read is the mean of its block of stored pixels: pixel (i, j) at
// half size covers stored pixels {2i, 2i+1} x {2j, 2j+1} (core/camera.h), exactly for lossless
// files (the four values of each block sum to a multiple of 4).
TEST(ImageIoTest, ResizedReadIsTheExactAreaMean) {
  TempDir tmp;
  ImageU8 img(38, 26, 3);
  for (int y = 0; y < img.height(); ++y)
    for (int x = 0; x < img.width(); ++x)
      for (int c = 0; c < 3; ++c)
        img(x, y, c) = static_cast<std::uint8_t>(((x / 2) * 9 + (y / 2) * 17 + c * 40) % 200 +
                                                 ((x % 2) * 2 + (y % 2)) * 12);
  WriteImage(tmp / "blocks.png", img);
  const ImageU8 half = ReadImageRgbResized(tmp / "blocks.png", 19, 13);
  ASSERT_EQ(half.width(), 19);
  ASSERT_EQ(half.height(), 13);
  for (int y = 0; y < 13; ++y)
    for (int x = 0; x < 19; ++x)
      for (int c = 0; c < 3; ++c) {
        const int sum = img(2 * x, 2 * y, c) + img(2 * x + 1, 2 * y, c) + img(2 * x, 2 * y + 1, c) +
                        img(2 * x + 1, 2 * y + 1, c);
        ASSERT_EQ(sum % 4, 0);
        ASSERT_EQ(half(x, y, c), sum / 4) << x << "," << y << "," << c;
      }
  EXPECT_THAT(InputErrorOf([&] { ReadImageRgbResized(tmp / "blocks.png", 39, 13); }),
              HasSubstr("only reductions"));
}

TEST(ImageIoTest, JpegReductionNeedsADivisibleSizeAndEnoughPixels) {
  EXPECT_EQ(JpegReductionFor(4000, 3000, 1000, 750), 4);
  EXPECT_EQ(JpegReductionFor(4000, 3000, 500, 375), 8);
  EXPECT_EQ(JpegReductionFor(4000, 3000, 1200, 900), 2);  // then area 2000x1500 -> 1200x900
  EXPECT_EQ(JpegReductionFor(4000, 3000, 2001, 1500), 1);
  EXPECT_EQ(JpegReductionFor(4002, 3000, 1000, 750), 2);  // 4002 is not divisible by 4
  EXPECT_EQ(JpegReductionFor(3072, 2048, 768, 512), 4);
}

// libjpeg's DCT scaling keeps the pixel grid: with 8x8 blocks of constant grey (a JPEG stores
// them exactly, up to rounding), pixel (i, j) of the 1/8 decode is the value of block (i, j), not
// of a neighbour half a pixel away.
TEST(ImageIoTest, JpegReducedDecodeKeepsThePixelGrid) {
  TempDir tmp;
  ImageU8 img(128, 96, 3);
  auto block_value = [](int bx, int by) { return (bx * 37 + by * 71) % 200 + 20; };
  for (int y = 0; y < 96; ++y)
    for (int x = 0; x < 128; ++x)
      for (int c = 0; c < 3; ++c)
        img(x, y, c) = static_cast<std::uint8_t>(block_value(x / 8, y / 8));
  ImageWriteOptions quality;
  quality.jpeg_quality = 100;
  WriteImage(tmp / "blocks.jpg", img, quality);
  ASSERT_EQ(JpegReductionFor(128, 96, 16, 12), 8);
  const ImageU8 eighth = ReadImageRgbResized(tmp / "blocks.jpg", 16, 12);
  for (int by = 0; by < 12; ++by)
    for (int bx = 0; bx < 16; ++bx)
      for (int c = 0; c < 3; ++c)
        ASSERT_NEAR(eighth(bx, by, c), block_value(bx, by), 1) << bx << "," << by << "," << c;
}

// A photo-like JPEG (smooth shading, edges, texture) read at 1/4 (DCT 1/4) and at 0.3 (DCT 1/2,
// then area) against the full decode followed by the area resize: the DCT low-pass differs from
// the box mean only in rounding and in the high frequencies the box filter lets through.
TEST(ImageIoTest, JpegReducedDecodeMatchesFullDecodeAndAreaResize) {
  TempDir tmp;
  ImageU8 img(640, 480, 3);
  std::uint32_t state = 12345;
  for (int y = 0; y < 480; ++y)
    for (int x = 0; x < 640; ++x) {
      state = state * 1664525u + 1013904223u;
      const double shade = 110 + 60 * std::sin(x * 0.021) * std::cos(y * 0.017);
      const double edge = ((x / 53 + y / 41) % 2) * 40;
      const double texture = static_cast<double>(state >> 28) - 8;
      for (int c = 0; c < 3; ++c)
        img(x, y, c) =
            static_cast<std::uint8_t>(std::clamp(shade + edge + texture + c * 15, 0.0, 255.0));
    }
  WriteImage(tmp / "photo.jpg", img);
  const ImageU8 full = ReadImageRgb(tmp / "photo.jpg");
  for (const auto [w, h] : {std::pair{160, 120}, std::pair{192, 144}}) {
    cv::Mat reference;
    cv::resize(AsMat(full.view()), reference, cv::Size(w, h), 0, 0, cv::INTER_AREA);
    const ImageU8 reduced = ReadImageRgbResized(tmp / "photo.jpg", w, h);
    ASSERT_EQ(reduced.width(), w);
    ASSERT_EQ(reduced.height(), h);
    double sum = 0;
    int worst = 0;
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x)
        for (int c = 0; c < 3; ++c) {
          const int d = std::abs(reduced(x, y, c) - reference.at<cv::Vec3b>(y, x)[c]);
          sum += d;
          worst = std::max(worst, d);
        }
    const double mean = sum / (3.0 * w * h);
    std::cout << w << "x" << h << ": mean |reduced - full+area| " << mean << ", max " << worst
              << "\n";
    EXPECT_LE(mean, 1.0) << w << "x" << h;
    EXPECT_LE(worst, 12) << w << "x" << h;
  }
}

TEST(ImageIoTest, GrayAnd16BitRoundTrip) {
  TempDir tmp;
  const ImageU8 gray = Pattern(19, 11, 1);
  WriteImage(tmp / "g.png", gray);
  ExpectEqual(gray, ReadImageGray(tmp / "g.png"));
  ImageU16 deep(9, 5, 1);
  for (int y = 0; y < 5; ++y)
    for (int x = 0; x < 9; ++x) deep(x, y) = static_cast<std::uint16_t>(60000 - 1000 * x - 7 * y);
  WriteImage16(tmp / "d.png", deep);
  const cv::Mat m = cv::imread(tmp / "d.png", cv::IMREAD_UNCHANGED);
  ASSERT_EQ(m.type(), CV_16UC1);
  EXPECT_EQ(m.at<std::uint16_t>(3, 8), deep(8, 3));
}

TEST(ImageIoTest, ReadImageSizeFromHeadersAndDecoder) {
  TempDir tmp;
  const ImageU8 img = Pattern(41, 29, 3);
  int w = 0, h = 0;
  for (const char* name : {"s.png", "s.jpg", "s.bmp", "s.tif"}) {
    WriteImage(tmp / name, img);
    ReadImageSize(tmp / name, &w, &h);
    EXPECT_EQ(w, 41) << name;
    EXPECT_EQ(h, 29) << name;
  }
}

std::string BigEndian32(std::uint32_t v) {
  return {static_cast<char>(v >> 24), static_cast<char>(v >> 16), static_cast<char>(v >> 8),
          static_cast<char>(v)};
}

TEST(ImageIoTest, DeclaredSizeAboveThePixelLimitIsRefusedBeforeDecoding) {
  TempDir tmp;
  const auto expect_refused = [&](const std::string& path, const std::string& size) {
    const std::string expected = path + ": image of " + size + " pixels exceeds the limit of " +
                                 std::to_string(kMaxImagePixels) + " pixels";
    EXPECT_EQ(InputErrorOf([&] { ReadImageRgb(path); }), expected);
    EXPECT_EQ(InputErrorOf([&] { ReadImageGray(path); }), expected);
    int w = 0, h = 0;
    EXPECT_EQ(InputErrorOf([&] { ReadImageSize(path, &w, &h); }), expected);
  };
  // A small PNG whose IHDR declares 30000 x 30000 (the decoder would allocate 2.7 GB).
  WriteImage(tmp / "small.png", Pattern(16, 16, 3));
  std::string png = ReadWholeFile(tmp / "small.png");
  png.replace(16, 8, BigEndian32(30000) + BigEndian32(30000));
  WriteTextFile(tmp / "huge.png", png);
  expect_refused(tmp / "huge.png", "30000x30000");
  // A JPEG whose start-of-frame declares 65535 x 65535.
  WriteImage(tmp / "small.jpg", Pattern(16, 16, 3));
  std::string jpg = ReadWholeFile(tmp / "small.jpg");
  const std::size_t sof = jpg.find("\xFF\xC0");
  ASSERT_NE(sof, std::string::npos);
  jpg.replace(sof + 5, 4, "\xFF\xFF\xFF\xFF");
  WriteTextFile(tmp / "huge.jpg", jpg);
  expect_refused(tmp / "huge.jpg", "65535x65535");
  // A big-endian TIFF whose first directory declares 20000 x 20000 (LONG values).
  const auto be16 = [](std::uint16_t v) {
    return std::string{static_cast<char>(v >> 8), static_cast<char>(v)};
  };
  std::string tif = "MM" + be16(42) + BigEndian32(8) + be16(2);
  for (const std::uint16_t tag : {256, 257})
    tif += be16(tag) + be16(4) + BigEndian32(1) + BigEndian32(20000);
  WriteTextFile(tmp / "huge.tif", tif + BigEndian32(0));
  expect_refused(tmp / "huge.tif", "20000x20000");
  // Netpbm and BMP headers (a BMP's negative height means top-down rows).
  // A binary PNM must also hold the bytes it declares.
  WriteTextFile(tmp / "huge.ppm", "P6\n# comment\n30000 30000\n255\n");
  EXPECT_EQ(InputErrorOf([&] { ReadImageRgb(tmp / "huge.ppm"); }),
            tmp / "huge.ppm" + ": truncated PNM: 0 of 2700000000 pixel bytes");
  WriteTextFile(tmp / "huge.pgm", "P2\n30000 30000\n255\n1 2 3\n");
  expect_refused(tmp / "huge.pgm", "30000x30000");
  std::string bmp = "BM" + std::string(12, '\0') + std::string("\x28\0\0\0", 4) +
                    std::string("\x30\x75\0\0", 4) + std::string("\xD0\x8A\xFF\xFF", 4);
  WriteTextFile(tmp / "huge.bmp", bmp + std::string(32, '\0'));
  expect_refused(tmp / "huge.bmp", "30000x30000");
  // Formats whose header is not read are not decoded at all.
  WriteTextFile(tmp / "x.webp", std::string("RIFF\x10\0\0\0WEBPVP8 ", 16) + std::string(16, '\0'));
  EXPECT_EQ(InputErrorOf([&] { ReadImageRgb(tmp / "x.webp"); }),
            tmp / "x.webp" + ": cannot decode image (not a PNG, JPEG, TIFF, PNM or BMP file)");
}

TEST(ImageIoTest, MissingAndCorruptFiles) {
  TempDir tmp;
  EXPECT_THAT(InputErrorOf([&] { ReadImageRgb(tmp / "none.png"); }),
              HasSubstr("none.png: image file not found"));
  WriteTextFile(tmp / "bad.png", "this is not a png at all");
  EXPECT_THAT(InputErrorOf([&] { ReadImageRgb(tmp / "bad.png"); }), HasSubstr("cannot decode"));
  EXPECT_THAT(InputErrorOf([&] { ReadImageGray(tmp / "bad.png"); }), HasSubstr("bad.png"));
  int w, h;
  EXPECT_THAT(InputErrorOf([&] { ReadImageSize(tmp / "bad.png", &w, &h); }),
              HasSubstr("cannot decode"));
  // A JPEG cut after its header still fails to decode as a whole image.
  WriteImage(tmp / "full.jpg", Pattern(64, 64, 3));
  const std::string bytes = ReadWholeFile(tmp / "full.jpg");
  WriteTextFile(tmp / "cut.jpg", bytes.substr(0, 20));
  EXPECT_THAT(InputErrorOf([&] { ReadImageRgb(tmp / "cut.jpg"); }), HasSubstr("cut.jpg"));
  // Cut in the middle of the scan data: libjpeg would fill with grey; we refuse it.
  WriteTextFile(tmp / "half.jpg", bytes.substr(0, bytes.size() / 2));
  EXPECT_THAT(InputErrorOf([&] { ReadImageRgb(tmp / "half.jpg"); }), HasSubstr("truncated JPEG"));
  // A PNG cut short (no IEND chunk) is refused before libpng prints "Read Error".
  WriteImage(tmp / "full.png", Pattern(64, 64, 3));
  const std::string png = ReadWholeFile(tmp / "full.png");
  WriteTextFile(tmp / "half.png", png.substr(0, png.size() / 2));
  EXPECT_EQ(InputErrorOf([&] { ReadImageRgb(tmp / "half.png"); }),
            tmp / "half.png" + ": cannot decode image (truncated PNG: no IEND chunk)");
  // A binary PPM shorter than its header declares is refused from the header (size too).
  WriteTextFile(tmp / "cut.ppm", "P6\n8 8\n255\nabc");
  EXPECT_EQ(InputErrorOf([&] { ReadImageRgb(tmp / "cut.ppm"); }),
            tmp / "cut.ppm" + ": truncated PNM: 3 of 192 pixel bytes");
  EXPECT_EQ(InputErrorOf([&] { ReadImageSize(tmp / "cut.ppm", &w, &h); }),
            tmp / "cut.ppm" + ": truncated PNM: 3 of 192 pixel bytes");
}

TEST(ImageIoTest, WriteFileAtomicallyLeavesNothingOnFailure) {
  TempDir tmp;
  const std::string target = tmp / "out.txt";
  WriteTextFile(target, "old");
  EXPECT_THROW(WriteFileAtomically(target,
                                   [](const std::string& temp) {
                                     WriteTextFile(temp, "half");
                                     SKYSWEEP_FAIL() << "writer failed";
                                   }),
               InputError);
  EXPECT_EQ(ReadWholeFile(target), "old");
  EXPECT_EQ(CountEntries(tmp.path()), 1);
  WriteFileAtomically(target, [](const std::string& temp) {
    EXPECT_EQ(fs::path(temp).extension(), ".txt");
    WriteTextFile(temp, "new");
  });
  EXPECT_EQ(ReadWholeFile(target), "new");
  EXPECT_EQ(CountEntries(tmp.path()), 1);
  EXPECT_THAT(InputErrorOf([&] { WriteImage(tmp / "nodir/x.png", Pattern(4, 4, 1)); }),
              HasSubstr("does not exist"));
  EXPECT_THAT(InputErrorOf([&] { WriteImage(tmp / "x.unknownext", Pattern(4, 4, 1)); }),
              HasSubstr("cannot write image"));
  EXPECT_EQ(CountEntries(tmp.path()), 1);
}

TEST(ImageIoTest, EnsureDirectory) {
  TempDir tmp;
  EnsureDirectory(tmp / "a/b/c");
  EXPECT_TRUE(fs::is_directory(tmp.path() / "a/b/c"));
  EnsureDirectory(tmp / "a/b/c");  // idempotent
  WriteTextFile(tmp / "file", "x");
  EXPECT_THAT(InputErrorOf([&] { EnsureDirectory(tmp / "file"); }), HasSubstr("not a folder"));
}

TEST(OpenCvImageTest, AsMatIsZeroCopyAndHonoursStride) {
  ImageU8 img = Pattern(13, 7, 3, /*stride=*/13 * 3 + 9);
  const cv::Mat m = AsMat(img);
  EXPECT_EQ(m.data, img.data());
  EXPECT_EQ(m.step[0], static_cast<std::size_t>(13 * 3 + 9));
  EXPECT_EQ(m.type(), CV_8UC3);
  EXPECT_EQ(m.at<cv::Vec3b>(6, 12)[1], img(12, 6, 1));
  ImageF32 f(5, 3, 1);
  f(4, 2) = 2.5f;
  EXPECT_EQ(AsMat(f.view()).at<float>(2, 4), 2.5f);
  // Deep copy from a non-continuous ROI.
  cv::Mat big(20, 30, CV_8UC1);
  for (int y = 0; y < 20; ++y)
    for (int x = 0; x < 30; ++x) big.at<std::uint8_t>(y, x) = static_cast<std::uint8_t>(x + y * 3);
  const ImageU8 roi = ImageFromMatU8(big(cv::Rect(5, 2, 7, 4)));
  ASSERT_EQ(roi.width(), 7);
  EXPECT_EQ(roi(0, 0), big.at<std::uint8_t>(2, 5));
  EXPECT_EQ(roi(6, 3), big.at<std::uint8_t>(5, 11));
}

}  // namespace
}  // namespace skysweep
