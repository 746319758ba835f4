#include "skysweep/io/point_cloud.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cstring>
#include <sstream>

#include "test_util.h"

namespace skysweep {
namespace {

using ::skysweep::testing::InputErrorOf;
using ::skysweep::testing::ReadWholeFile;
using ::skysweep::testing::TempDir;
using ::testing::HasSubstr;

TEST(PointCloudTest, HeaderAndPayloadParse) {
  TempDir tmp;
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.4, Eigen::Vector3d(0.2, 1, 0.1).normalized()).toRotationMatrix();
  const Camera cam = Camera::FromIntrinsics(50, 55, 4.5, 3.0, 9, 7, R, Eigen::Vector3d(1, 2, -3));
  ImageF32 depth(9, 7, 1);
  ImageU8 rgb(9, 7, 3);
  int valid = 0;
  for (int y = 0; y < 7; ++y)
    for (int x = 0; x < 9; ++x) {
      depth(x, y) = (x * y) % 4 == 1 ? 0.0f : 5.0f + 0.5f * x + 0.25f * y;
      valid += depth(x, y) > 0;
      for (int c = 0; c < 3; ++c) rgb(x, y, c) = static_cast<std::uint8_t>(x * 20 + c * 3 + y);
    }
  const long long n = WriteDepthPly(tmp / "p.ply", depth, cam, rgb);
  EXPECT_EQ(n, valid);

  const std::string bytes = ReadWholeFile(tmp / "p.ply");
  const std::size_t end = bytes.find("end_header\n");
  ASSERT_NE(end, std::string::npos);
  std::istringstream header(bytes.substr(0, end));
  std::vector<std::string> lines;
  for (std::string l; std::getline(header, l);) lines.push_back(l);
  EXPECT_EQ(lines[0], "ply");
  EXPECT_EQ(lines[1], "format binary_little_endian 1.0");
  EXPECT_THAT(bytes.substr(0, end),
              HasSubstr("element vertex " + std::to_string(valid) +
                        "\n"
                        "property float x\nproperty float y\nproperty float z\n"
                        "property uchar red\nproperty uchar green\nproperty uchar blue\n"));
  const std::size_t payload = end + std::strlen("end_header\n");
  ASSERT_EQ(bytes.size() - payload, static_cast<std::size_t>(valid) * 15);

  // Points come in row-major order of the valid pixels; each reprojects to its pixel centre at
  // its z-depth and carries the pixel's colour.
  std::size_t k = 0;
  for (int y = 0; y < 7; ++y)
    for (int x = 0; x < 9; ++x) {
      if (depth(x, y) <= 0) continue;
      float xyz[3];
      std::memcpy(xyz, bytes.data() + payload + 15 * k, 12);
      const auto* col = reinterpret_cast<const std::uint8_t*>(bytes.data() + payload + 15 * k + 12);
      const Eigen::Vector3d X(xyz[0], xyz[1], xyz[2]);
      EXPECT_NEAR(cam.WorldToCamera(X).z(), depth(x, y), 1e-5);
      const auto p = cam.Project(X);
      ASSERT_TRUE(p.has_value());
      EXPECT_NEAR(p->x(), x + 0.5, 1e-4);
      EXPECT_NEAR(p->y(), y + 0.5, 1e-4);
      EXPECT_EQ(col[0], rgb(x, y, 0));
      EXPECT_EQ(col[1], rgb(x, y, 1));
      EXPECT_EQ(col[2], rgb(x, y, 2));
      ++k;
    }
}

TEST(PointCloudTest, ResizesImageAndRejectsWrongCamera) {
  TempDir tmp;
  const Camera cam = Camera::FromIntrinsics(50, 50, 4, 3, 8, 6);
  ImageF32 depth(8, 6, 1);
  depth.Fill(2.0f);
  ImageU8 big(16, 12, 1);
  big.Fill(77);
  EXPECT_EQ(WriteDepthPly(tmp / "a.ply", depth, cam, big), 48);
  const std::string bytes = ReadWholeFile(tmp / "a.ply");
  EXPECT_EQ(static_cast<unsigned char>(bytes[bytes.size() - 1]), 77);  // gray replicated
  const Camera wrong = Camera::FromIntrinsics(50, 50, 4, 3, 9, 6);
  EXPECT_THAT(InputErrorOf([&] { WriteDepthPly(tmp / "b.ply", depth, wrong, big); }),
              HasSubstr("camera is 9x6 but the depth map is 8x6"));
}

}  // namespace
}  // namespace skysweep
