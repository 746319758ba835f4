#include "skysweep/io/image_io.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <opencv2/imgcodecs.hpp>

#include "io_test_util.h"
#include "io/opencv_image.h"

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
      for (int c = 0; c < channels; ++c) img(x, y, c) = static_cast<std::uint8_t>(x * 7 + y * 13 + c * 50);
  return img;
}

void ExpectEqual(const ImageU8& a, const ImageU8& b) {
  ASSERT_EQ(a.width(), b.width());
  ASSERT_EQ(a.height(), b.height());
  ASSERT_EQ(a.channels(), b.channels());
  for (int y = 0; y < a.height(); ++y)
    for (int x = 0; x < a.width(); ++x)
      for (int c = 0; c < a.channels(); ++c) ASSERT_EQ(a(x, y, c), b(x, y, c)) << x << "," << y << "," << c;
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
  EXPECT_THAT(InputErrorOf([&] { ReadImageSize(tmp / "bad.png", &w, &h); }), HasSubstr("cannot decode"));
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
