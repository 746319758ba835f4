#include "skysweep/io/strecha.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>

#include "skysweep/io/image_io.h"
#include "test_util.h"

namespace skysweep {
namespace {

namespace fs = std::filesystem;
using ::skysweep::testing::CountEntries;
using ::skysweep::testing::InputErrorOf;
using ::skysweep::testing::TempDir;
using ::skysweep::testing::WriteTextFile;
using ::testing::HasSubstr;

// A camera looking along world +y (R columns = camera axes in world), centre (cx, -10, 1).
std::string CameraText(double centre_x, const std::string& distortion = "0 0 0",
                       const std::string& r_row1 = "1 0 0", const std::string& size = "32 24") {
  return "30 0 16\n0 31 12\n0 0 1\n" + distortion + "\n" + r_row1 + "\n0 0 1\n0 -1 0\n" +
         std::to_string(centre_x) + " -10 1\n" + size + "\n";
}

void MakeDataSet(const TempDir& tmp) {
  fs::create_directories(tmp.path() / "ds/images");
  for (int i = 0; i < 3; ++i) {
    const std::string name = "000" + std::to_string(i) + ".png";
    WriteImage(tmp / ("ds/images/" + name), ImageU8(32, 24, 3));
    WriteTextFile(tmp / ("ds/gt_dense_cameras/" + name + ".camera"), CameraText(2.0 * i));
  }
}

TEST(StrechaTest, ReadsCameraFile) {
  TempDir tmp;
  WriteTextFile(tmp / "c.camera", CameraText(3.5));
  const Camera c = ReadStrechaCamera(tmp / "c.camera");
  EXPECT_EQ(c.fx(), 30);
  EXPECT_EQ(c.fy(), 31);
  EXPECT_EQ(c.cx(), 16);
  EXPECT_EQ(c.width(), 32);
  EXPECT_EQ(c.height(), 24);
  EXPECT_EQ(c.C(), Eigen::Vector3d(3.5, -10, 1));
  // R is camera-to-world: the optical axis (third column) is world +y.
  EXPECT_EQ(c.OpticalAxis(), Eigen::Vector3d(0, 1, 0));
  const auto p = c.Project(Eigen::Vector3d(3.5, 0, 1));  // straight ahead
  ASSERT_TRUE(p.has_value());
  EXPECT_NEAR(p->x(), 16, 1e-12);
  EXPECT_NEAR(p->y(), 12, 1e-12);
}

TEST(StrechaTest, ImportsDataSetInNameOrder) {
  TempDir tmp;
  MakeDataSet(tmp);
  const SparseModel m = ImportStrecha(tmp / "ds");
  ASSERT_EQ(m.images.size(), 3u);
  EXPECT_EQ(m.ImageNamesInOrder(), (std::vector<std::string>{"0000.png", "0001.png", "0002.png"}));
  const std::vector<int> ids = m.ImageIdsInNameOrder();
  EXPECT_NEAR(m.CameraOf(ids[2]).C().x(), 4.0, 1e-12);
  EXPECT_EQ(m.cameras.at(m.images.at(ids[0]).camera_id).model, "PINHOLE");
}

TEST(StrechaTest, BadCameraFiles) {
  TempDir tmp;
  auto error_for = [&](const std::string& text) {
    WriteTextFile(tmp / "x.camera", text);
    return InputErrorOf([&] { ReadStrechaCamera(tmp / "x.camera"); });
  };
  EXPECT_THAT(InputErrorOf([&] { ReadStrechaCamera(tmp / "none.camera"); }),
              HasSubstr("none.camera"));
  EXPECT_THAT(error_for("30 0 16\n0 31 12\n0 0 1\n0 0 0\n"), HasSubstr("expected 9 lines"));
  EXPECT_THAT(error_for(CameraText(0, "0.1 0 0")), HasSubstr("x.camera:4: radial distortion"));
  EXPECT_THAT(error_for(CameraText(0, "0 0 0", "1 0.3 0")), HasSubstr("not a rotation"));
  EXPECT_THAT(error_for(CameraText(0, "0 0 0", "-1 0 0")), HasSubstr("not a proper rotation"));
  EXPECT_THAT(error_for(CameraText(0, "0 0 0", "1 0 nan")), HasSubstr("x.camera:5"));
  EXPECT_THAT(error_for(CameraText(0, "0 0 0", "1 0 0", "32.5 24")), HasSubstr("x.camera:9"));
  EXPECT_THAT(error_for("0 0 16\n0 31 12\n0 0 1\n0 0 0\n1 0 0\n0 0 1\n0 -1 0\n0 0 0\n32 24\n"),
              HasSubstr("singular"));
  EXPECT_THAT(error_for("30 0 16\n0 31 12 5\n0 0 1\n0 0 0\n1 0 0\n0 0 1\n0 -1 0\n0 0 0\n32 24\n"),
              HasSubstr("x.camera:2: K row 2 needs 3 numbers"));
}

TEST(StrechaTest, BadDataSets) {
  TempDir tmp;
  EXPECT_THAT(InputErrorOf([&] { ImportStrecha(tmp / "none"); }), HasSubstr("not found"));
  fs::create_directories(tmp.path() / "empty");
  EXPECT_THAT(InputErrorOf([&] { ImportStrecha(tmp / "empty"); }), HasSubstr("no images"));
  MakeDataSet(tmp);
  fs::remove(tmp.path() / "ds/gt_dense_cameras/0001.png.camera");
  EXPECT_THAT(InputErrorOf([&] { ImportStrecha(tmp / "ds"); }),
              HasSubstr("0001.png: no camera file"));
  WriteTextFile(tmp / "ds/gt_dense_cameras/0001.png.camera",
                CameraText(2, "0 0 0", "1 0 0", "64 48"));
  EXPECT_THAT(InputErrorOf([&] { ImportStrecha(tmp / "ds"); }),
              HasSubstr("0001.png: image is 32x24 but"));
  WriteTextFile(tmp / "ds/images/0001.png", "corrupt");
  EXPECT_THAT(InputErrorOf([&] { ImportStrecha(tmp / "ds"); }),
              HasSubstr("0001.png: cannot decode"));
  EXPECT_EQ(CountEntries(tmp.path() / "ds/images"), 3);
}

}  // namespace
}  // namespace skysweep
