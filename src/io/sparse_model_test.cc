#include "skysweep/io/sparse_model.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <filesystem>
#include <limits>
#include <random>

#include "test_util.h"

namespace skysweep {
namespace {

namespace fs = std::filesystem;
using ::skysweep::testing::InputErrorOf;
using ::skysweep::testing::TempDir;
using ::skysweep::testing::WriteTextFile;
using ::testing::HasSubstr;

Eigen::Matrix3d RandomRotation(std::mt19937& rng) {
  std::normal_distribution<double> n(0, 1);
  Eigen::Quaterniond q(n(rng), n(rng), n(rng), n(rng));
  return q.normalized().toRotationMatrix();
}

SparseModel MakeModel() {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-10, 10);
  SparseModel m;
  m.cameras[3] = {3, "PINHOLE", 640, 480, {500.25, 501.5, 320.125, 239.75}};
  m.cameras[8] = {8, "SIMPLE_PINHOLE", 101, 77, {90.0 / 7.0, 50.5, 38.1}};
  const char* names[3] = {"b.png", "a.png", "c dir/with space.png"};
  for (int i = 0; i < 3; ++i) {
    ColmapImage img;
    img.id = 10 + i;
    img.name = names[i];
    img.camera_id = i == 1 ? 8 : 3;
    img.qvec = RotationToQuaternion(RandomRotation(rng));
    img.tvec = Eigen::Vector3d(u(rng), u(rng), u(rng));
    for (int k = 0; k < 4 + i; ++k) {
      ColmapPoint2D p;
      p.xy = Eigen::Vector2d(u(rng) + 20, u(rng) + 20);
      p.point3d_id = k % 2 == 0 ? 100 + k : -1;
      img.points2d.push_back(p);
    }
    m.images[img.id] = img;
  }
  m.images[11].points2d.clear();  // an empty POINTS2D line
  for (int k = 0; k < 4; ++k) {
    ColmapPoint3D p;
    p.id = 100 + k;
    p.xyz = Eigen::Vector3d(u(rng), u(rng), u(rng) + 30);
    p.rgb[0] = static_cast<std::uint8_t>(10 * k);
    p.rgb[1] = 255;
    p.rgb[2] = static_cast<std::uint8_t>(k);
    p.error = 0.1 * k + 1.0 / 3.0;
    p.track = {{10, k}, {12, k + 1}};
    m.points3d[p.id] = p;
  }
  return m;
}

void ExpectModelsEqual(const SparseModel& a, const SparseModel& b) {
  ASSERT_EQ(a.cameras.size(), b.cameras.size());
  for (const auto& [id, c] : a.cameras) {
    const ColmapCamera& d = b.cameras.at(id);
    EXPECT_EQ(c.id, d.id);
    EXPECT_EQ(c.model, d.model);
    EXPECT_EQ(c.width, d.width);
    EXPECT_EQ(c.height, d.height);
    EXPECT_EQ(c.params, d.params);  // exact: text uses max_digits10
  }
  ASSERT_EQ(a.images.size(), b.images.size());
  for (const auto& [id, im] : a.images) {
    const ColmapImage& jm = b.images.at(id);
    EXPECT_EQ(im.name, jm.name);
    EXPECT_EQ(im.camera_id, jm.camera_id);
    EXPECT_EQ(im.qvec, jm.qvec);
    EXPECT_EQ(im.tvec, jm.tvec);
    ASSERT_EQ(im.points2d.size(), jm.points2d.size()) << im.name;
    for (std::size_t k = 0; k < im.points2d.size(); ++k) {
      EXPECT_EQ(im.points2d[k].xy, jm.points2d[k].xy);
      EXPECT_EQ(im.points2d[k].point3d_id, jm.points2d[k].point3d_id);
    }
  }
  ASSERT_EQ(a.points3d.size(), b.points3d.size());
  for (const auto& [id, p] : a.points3d) {
    const ColmapPoint3D& q = b.points3d.at(id);
    EXPECT_EQ(p.xyz, q.xyz);
    EXPECT_EQ(p.rgb[0], q.rgb[0]);
    EXPECT_EQ(p.rgb[1], q.rgb[1]);
    EXPECT_EQ(p.rgb[2], q.rgb[2]);
    EXPECT_EQ(p.error, q.error);
    EXPECT_EQ(p.track, q.track);
  }
}

TEST(SparseModelTest, TextRoundTripIsExact) {
  TempDir tmp;
  const SparseModel m = MakeModel();
  WriteSparseModelText(m, tmp / "model");
  ExpectModelsEqual(m, ReadSparseModelText(tmp / "model"));
  ExpectModelsEqual(m, ReadSparseModel(tmp / "model"));
  EXPECT_EQ(testing::CountEntries(tmp.path()), 1) << "no temporary folder may be left behind";
  EXPECT_EQ(testing::CountEntries(tmp.path() / "model"), 3);
}

TEST(SparseModelTest, BinaryRoundTripIsExact) {
  TempDir tmp;
  const SparseModel m = MakeModel();
  WriteSparseModelBinary(m, tmp / "model");
  ExpectModelsEqual(m, ReadSparseModelBinary(tmp / "model"));
  ExpectModelsEqual(m, ReadSparseModel(tmp / "model"));  // falls back to .bin
}

TEST(SparseModelTest, TextAndBinaryAgree) {
  TempDir tmp;
  const SparseModel m = MakeModel();
  WriteSparseModelBinary(m, tmp / "model");
  WriteSparseModelText(ReadSparseModelBinary(tmp / "model"), tmp / "text");
  ExpectModelsEqual(m, ReadSparseModelText(tmp / "text"));
}

TEST(SparseModelTest, OverwritesExistingModelFolder) {
  TempDir tmp;
  SparseModel m = MakeModel();
  WriteSparseModelText(m, tmp / "model");
  m.points3d.clear();
  WriteSparseModelText(m, tmp / "model");
  EXPECT_TRUE(ReadSparseModel(tmp / "model").points3d.empty());
  EXPECT_EQ(testing::CountEntries(tmp.path() / "model"), 3);
}

TEST(SparseModelTest, MissingPoints3DIsAccepted) {
  TempDir tmp;
  WriteSparseModelText(MakeModel(), tmp / "model");
  fs::remove(tmp.path() / "model" / "points3D.txt");
  const SparseModel m = ReadSparseModel(tmp / "model");
  EXPECT_EQ(m.images.size(), 3u);
  EXPECT_TRUE(m.points3d.empty());
}

TEST(SparseModelTest, QuaternionRoundTrip) {
  std::mt19937 rng(3);
  for (int i = 0; i < 200; ++i) {
    const Eigen::Matrix3d R = RandomRotation(rng);
    const Eigen::Vector4d q = RotationToQuaternion(R);
    EXPECT_GE(q[0], 0);
    EXPECT_NEAR(q.norm(), 1.0, 1e-12);
    EXPECT_LT((QuaternionToRotation(q) - R).cwiseAbs().maxCoeff(), 1e-12);
  }
  // Convention check: q = (cos(a/2), 0, 0, sin(a/2)) rotates x towards y.
  const double a = 0.3;
  const Eigen::Matrix3d Rz = QuaternionToRotation({std::cos(a / 2), 0, 0, std::sin(a / 2)});
  EXPECT_NEAR(Rz(1, 0), std::sin(a), 1e-15);
  EXPECT_NEAR(Rz(0, 1), -std::sin(a), 1e-15);
}

TEST(SparseModelTest, ConsecutiveBaselinesFollowNameOrder) {
  SparseModel m;
  const Eigen::Matrix3d R = Eigen::Matrix3d::Identity();
  for (const auto& [name, x] : {std::pair{"b.jpg", 3.0}, {"a.jpg", 0.0}, {"c.jpg", 7.0}}) {
    m.AddImage(name, Camera::FromIntrinsics(500, 500, 320, 240, 640, 480, R, {x, 0, 0}));
  }
  const std::vector<double> b = m.ConsecutiveBaselines();
  ASSERT_EQ(b.size(), 2u);
  EXPECT_NEAR(b[0], 3.0, 1e-12);
  EXPECT_NEAR(b[1], 4.0, 1e-12);
  EXPECT_TRUE(SparseModel().ConsecutiveBaselines().empty());
}

TEST(SparseModelTest, AddImageAndCameraOfAgreeWithCamera) {
  std::mt19937 rng(11);
  const Eigen::Matrix3d R = RandomRotation(rng);
  const Eigen::Vector3d C(1.5, -2.0, 7.25);
  const Camera cam = Camera::FromIntrinsics(800, 810, 330.5, 240.25, 661, 481, R, C);
  SparseModel m;
  const int id = m.AddImage("x.jpg", cam);
  const Camera back = m.CameraOf(id);
  EXPECT_LT((back.K() - cam.K()).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((back.R() - R).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_LT((back.C() - C).cwiseAbs().maxCoeff(), 1e-12);
  EXPECT_EQ(back.width(), 661);
  EXPECT_EQ(back.height(), 481);
  // COLMAP pose: X_cam = R(q) X + t must equal the skysweep camera frame.
  const ColmapImage& img = m.images.at(id);
  const Eigen::Vector3d X(3, 4, 20);
  const Eigen::Vector3d colmap_cam = QuaternionToRotation(img.qvec) * X + img.tvec;
  EXPECT_LT((colmap_cam - cam.WorldToCamera(X)).norm(), 1e-9);
  EXPECT_THAT(InputErrorOf([&] { m.AddImage("x.jpg", cam); }), HasSubstr("already"));
  EXPECT_THAT(InputErrorOf([&] { m.CameraOf(999); }), HasSubstr("999"));
}

TEST(SparseModelTest, NameOrderAndLookups) {
  const SparseModel m = MakeModel();
  EXPECT_EQ(m.ImageNamesInOrder(),
            (std::vector<std::string>{"a.png", "b.png", "c dir/with space.png"}));
  EXPECT_EQ(m.ImageIdsInNameOrder(), (std::vector<int>{11, 10, 12}));
  ASSERT_NE(m.FindImage("b.png"), nullptr);
  EXPECT_EQ(m.FindImage("b.png")->id, 10);
  EXPECT_EQ(m.FindImage("nope"), nullptr);
  // Image 10 observes points 100 and 102 (even k), image 11 none.
  const auto seen = m.PointsSeenBy(10);
  ASSERT_EQ(seen.size(), 2u);
  EXPECT_EQ(seen[0], m.points3d.at(100).xyz);
  EXPECT_EQ(seen[1], m.points3d.at(102).xyz);
  EXPECT_TRUE(m.PointsSeenBy(11).empty());
  // SIMPLE_PINHOLE: fx = fy = f.
  const Camera c = m.CameraOf(11);
  EXPECT_EQ(c.fx(), 90.0 / 7.0);
  EXPECT_EQ(c.fy(), 90.0 / 7.0);
  EXPECT_EQ(c.cx(), 50.5);
}

// ----------------------------------------------------------------------------------------------
// Error paths.

constexpr char kImagesTxt[] =
    "# header\n"
    "1 1 0 0 0 0 0 0 1 a.png\n"
    "\n";

std::string ModelWithCameraLine(const TempDir& tmp, const std::string& camera_line) {
  const std::string dir = tmp / "m";
  WriteTextFile(dir + "/cameras.txt", "# comment\n# comment\n" + camera_line + "\n");
  WriteTextFile(dir + "/images.txt", kImagesTxt);
  return dir;
}

TEST(SparseModelErrorTest, MissingFolderAndFiles) {
  TempDir tmp;
  EXPECT_THAT(InputErrorOf([&] { ReadSparseModel(tmp / "absent"); }), HasSubstr("absent"));
  fs::create_directories(tmp.path() / "empty");
  EXPECT_THAT(InputErrorOf([&] { ReadSparseModel(tmp / "empty"); }),
              HasSubstr("no COLMAP model found"));
  WriteTextFile(tmp / "noimages/cameras.txt", "1 PINHOLE 10 10 5 5 5 5\n");
  EXPECT_THAT(InputErrorOf([&] { ReadSparseModel(tmp / "noimages"); }),
              HasSubstr("images.txt: file not found"));
}

TEST(SparseModelErrorTest, MalformedLineNamesFileAndLine) {
  TempDir tmp;
  const std::string dir = ModelWithCameraLine(tmp, "1 PINHOLE 640 abc 500 500 320 240");
  const std::string msg = InputErrorOf([&] { ReadSparseModel(dir); });
  EXPECT_THAT(msg, HasSubstr(dir + "/cameras.txt:3"));
  EXPECT_THAT(msg, HasSubstr("HEIGHT"));
  const std::string dir2 = ModelWithCameraLine(tmp, "1 PINHOLE 640");
  EXPECT_THAT(InputErrorOf([&] { ReadSparseModel(dir2); }), HasSubstr("cameras.txt:3"));
  const std::string dir3 = ModelWithCameraLine(tmp, "1 PINHOLE 640 480 500 500 320");
  EXPECT_THAT(InputErrorOf([&] { ReadSparseModel(dir3); }), HasSubstr("needs 4 parameters"));
}

TEST(SparseModelErrorTest, MalformedImagesLines) {
  TempDir tmp;
  const std::string dir = ModelWithCameraLine(tmp, "1 PINHOLE 640 480 500 500 320 240");
  WriteTextFile(dir + "/images.txt", "1 1 0 0 0 0 0 0 1 a.png\n1.0 2.0\n");
  EXPECT_THAT(InputErrorOf([&] { ReadSparseModel(dir); }), HasSubstr("images.txt:2"));
  WriteTextFile(dir + "/images.txt", "# c\n1 1 0 0 0 0 0 0 7 a.png\n\n");
  EXPECT_THAT(InputErrorOf([&] { ReadSparseModel(dir); }),
              HasSubstr("images.txt:2: image 1 refers to unknown CAMERA_ID 7"));
  WriteTextFile(dir + "/images.txt", "1 0 0 0 0 0 0 0 1 a.png\n\n");
  EXPECT_THAT(InputErrorOf([&] { ReadSparseModel(dir); }), HasSubstr("quaternion is zero"));
  WriteTextFile(dir + "/images.txt", "1 1 0 0 0 0 inf 0 1 a.png\n\n");
  EXPECT_THAT(InputErrorOf([&] { ReadSparseModel(dir); }), HasSubstr("images.txt:1: TY"));
  WriteTextFile(dir + "/images.txt", "1 1 0 0 0 0 0 0 1 a.png\n\n1 1 0 0 0 0 0 0 1 b.png\n\n");
  EXPECT_THAT(InputErrorOf([&] { ReadSparseModel(dir); }), HasSubstr("duplicate IMAGE_ID 1"));
  WriteTextFile(dir + "/images.txt", kImagesTxt);
  WriteTextFile(dir + "/points3D.txt", "# c\n1 0 0 0 300 0 0 0.5\n");
  EXPECT_THAT(InputErrorOf([&] { ReadSparseModel(dir); }), HasSubstr("points3D.txt:2"));
}

TEST(SparseModelErrorTest, DistortionModelsAreRejected) {
  TempDir tmp;
  for (const char* line :
       {"1 SIMPLE_RADIAL 640 480 500 320 240 0.1", "1 OPENCV 640 480 500 500 320 240 0.1 0 0 0",
        "1 RADIAL 640 480 1 2 3 4 5"}) {
    const std::string dir = ModelWithCameraLine(tmp, line);
    const std::string msg = InputErrorOf([&] { ReadSparseModel(dir); });
    EXPECT_THAT(msg, HasSubstr("cameras.txt:3"));
    EXPECT_THAT(msg, HasSubstr("distortion model"));
    EXPECT_THAT(msg, HasSubstr("undistort"));
  }
  const std::string dir = ModelWithCameraLine(tmp, "1 WEIRD 640 480 1 2 3");
  EXPECT_THAT(InputErrorOf([&] { ReadSparseModel(dir); }),
              HasSubstr("unknown camera model 'WEIRD'"));
}

TEST(SparseModelErrorTest, NonFiniteOrSingularK) {
  TempDir tmp;
  const std::string d1 = ModelWithCameraLine(tmp, "1 PINHOLE 640 480 nan 500 320 240");
  EXPECT_THAT(InputErrorOf([&] { ReadSparseModel(d1); }), HasSubstr("not finite"));
  const std::string d2 = ModelWithCameraLine(tmp, "1 PINHOLE 640 480 0 500 320 240");
  EXPECT_THAT(InputErrorOf([&] { ReadSparseModel(d2); }), HasSubstr("singular"));
  const std::string d3 = ModelWithCameraLine(tmp, "1 SIMPLE_PINHOLE 640 480 -3 320 240");
  EXPECT_THAT(InputErrorOf([&] { ReadSparseModel(d3); }), HasSubstr("not positive"));
  const std::string d4 = ModelWithCameraLine(tmp, "1 PINHOLE 0 480 500 500 320 240");
  EXPECT_THAT(InputErrorOf([&] { ReadSparseModel(d4); }), HasSubstr("cameras.txt:3"));
}

TEST(SparseModelErrorTest, TruncatedOrCorruptBinary) {
  TempDir tmp;
  WriteSparseModelBinary(MakeModel(), tmp / "m");
  const fs::path images = tmp.path() / "m" / "images.bin";
  const auto size = fs::file_size(images);
  fs::resize_file(images, size - 5);
  std::string msg = InputErrorOf([&] { ReadSparseModel(tmp / "m"); });
  EXPECT_THAT(msg, HasSubstr("images.bin: byte offset"));
  EXPECT_THAT(msg, HasSubstr("truncated"));
  // Absurd count in cameras.bin.
  WriteTextFile(tmp / "m/cameras.bin", std::string("\xff\xff\xff\xff\xff\xff\xff\x0f", 8));
  EXPECT_THAT(InputErrorOf([&] { ReadSparseModel(tmp / "m"); }),
              HasSubstr("cameras.bin: byte offset 0"));
  // A distortion model id (2 = SIMPLE_RADIAL) in cameras.bin.
  SparseModel m = MakeModel();
  m.cameras[3].model = "SIMPLE_RADIAL";
  m.cameras[3].params = {500, 320, 240, 0.01};
  WriteSparseModelBinary(m, tmp / "d");
  msg = InputErrorOf([&] { ReadSparseModel(tmp / "d"); });
  EXPECT_THAT(msg, HasSubstr("cameras.bin: byte offset 8"));
  EXPECT_THAT(msg, HasSubstr("SIMPLE_RADIAL"));
}

TEST(SparseModelErrorTest, BinaryNonFinitePoint2DAndOutOfRangeIds) {
  TempDir tmp;
  SparseModel m = MakeModel();
  m.images[10].points2d[1].xy.y() = std::numeric_limits<double>::quiet_NaN();
  WriteSparseModelBinary(m, tmp / "nan");
  std::string msg = InputErrorOf([&] { ReadSparseModel(tmp / "nan"); });
  EXPECT_THAT(msg, HasSubstr("images.bin: byte offset"));
  EXPECT_THAT(msg, HasSubstr("point2D 1 is not finite"));
  // A track image_id above INT_MAX (written as uint32) must not become a negative id.
  m = MakeModel();
  m.points3d[101].track[1].first = -5;
  WriteSparseModelBinary(m, tmp / "track");
  msg = InputErrorOf([&] { ReadSparseModel(tmp / "track"); });
  EXPECT_THAT(msg, HasSubstr("points3D.bin: byte offset"));
  EXPECT_THAT(msg, HasSubstr("track element 1 (image_id 4294967291"));
}

}  // namespace
}  // namespace skysweep
