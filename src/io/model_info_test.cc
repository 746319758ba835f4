#include "skysweep/io/model_info.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>

#include "skysweep/io/image_io.h"
#include "test_util.h"

namespace skysweep {
namespace {

namespace fs = std::filesystem;
using ::skysweep::testing::InputErrorOf;
using ::skysweep::testing::TempDir;
using ::skysweep::testing::WriteTextFile;
using ::testing::HasSubstr;

TEST(ModelInfoTest, ReportsOrderSizesAndInconsistencies) {
  TempDir tmp;
  SparseModel m;
  // Added out of name order; centres 2 m apart along x.
  m.AddImage("c.png",
             Camera::FromIntrinsics(30, 30, 16, 12, 32, 24, Matrix3d::Identity(), {4, 0, 0}));
  m.AddImage("a.png",
             Camera::FromIntrinsics(30, 30, 16, 12, 32, 24, Matrix3d::Identity(), {0, 0, 0}));
  m.AddImage("b.png",
             Camera::FromIntrinsics(30, 30, 16, 12, 32, 24, Matrix3d::Identity(), {2, 0, 0}));
  WriteSparseModelText(m, tmp / "sparse");
  fs::create_directories(tmp.path() / "images");
  WriteImage(tmp / "images/a.png", ImageU8(32, 24, 3));
  WriteImage(tmp / "images/b.png", ImageU8(30, 24, 3));  // wrong size; c.png missing

  ModelInfoOptions options;
  options.sparse_dir = tmp / "sparse";
  const ModelInfo without = InspectSparseModel(options);
  EXPECT_TRUE(without.inconsistencies.empty());

  options.images_dir = tmp / "images";
  const ModelInfo info = InspectSparseModel(options);
  EXPECT_EQ(info.format, "text");
  EXPECT_EQ(info.cameras.size(), 3u);
  ASSERT_EQ(info.images.size(), 3u);
  EXPECT_EQ(info.images[0].name, "a.png");
  EXPECT_EQ(info.images[1].name, "b.png");
  EXPECT_EQ(info.images[2].name, "c.png");
  EXPECT_NEAR(info.images[1].baseline_to_previous, 2.0, 1e-12);
  EXPECT_NEAR(info.images[2].baseline_to_previous, 2.0, 1e-12);
  EXPECT_EQ(info.images[0].file_width, 32);
  ASSERT_EQ(info.inconsistencies.size(), 2u);
  EXPECT_THAT(info.inconsistencies[0],
              HasSubstr("image b.png: file is 30x24 but camera 3 says 32x24"));
  EXPECT_THAT(info.inconsistencies[1], HasSubstr("image c.png: file"));
  EXPECT_THAT(info.inconsistencies[1], HasSubstr("not found"));
  const std::string text = FormatModelInfo(info);
  EXPECT_THAT(text, HasSubstr("images: 3"));
  EXPECT_THAT(text, HasSubstr("inconsistencies: 2"));
  EXPECT_THAT(text, HasSubstr("image sizes found: 30x24 32x24"));
  EXPECT_LT(text.find("a.png"), text.find("b.png"));

  // An unreadable image is an inconsistency, not a crash.
  WriteTextFile(tmp / "images/c.png", "garbage");
  const ModelInfo again = InspectSparseModel(options);
  ASSERT_EQ(again.inconsistencies.size(), 2u);
  EXPECT_THAT(again.inconsistencies[1], HasSubstr("cannot decode"));
}

TEST(ModelInfoTest, UnreadableModelThrows) {
  TempDir tmp;
  ModelInfoOptions options;
  EXPECT_EQ(options.Validate().field, "sparse_dir");
  EXPECT_THAT(InputErrorOf([&] { InspectSparseModel(options); }), HasSubstr("sparse_dir"));
  options.sparse_dir = tmp / "missing";
  EXPECT_THAT(InputErrorOf([&] { InspectSparseModel(options); }), HasSubstr("missing"));
  options.sparse_dir = tmp.str();
  options.images_dir = tmp / "noimages";
  EXPECT_THAT(InputErrorOf([&] { InspectSparseModel(options); }),
              HasSubstr("image folder not found"));
}

}  // namespace
}  // namespace skysweep
