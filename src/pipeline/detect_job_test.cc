// RunDetect with the shipped detector on a synthetic town frame: the RoI JSON, mask and overlay
// it writes, outlines of given boxes, and errors that name the field or file and leave no output.
// Skips without LibTorch or without the shipped model.
#include "skysweep/pipeline/detect_job.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <opencv2/imgcodecs.hpp>
#include <string>
#include <tuple>

#include "skysweep/core/error.h"
#include "skysweep/io/image_io.h"
#include "skysweep/io/roi_json.h"
#include "skysweep/io/roi_mask.h"
#include "skysweep/pipeline/pipeline.h"
#include "skysweep/synth/synth.h"

namespace skysweep::pipeline {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;

class DetectJobTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = fs::temp_directory_path() / ("skysweep_detect_job_" + std::to_string(::getpid()));
    fs::remove_all(root_);
    fs::create_directories(root_);
    // The frame the Python detector test finds buildings in (seed 1, frame 2 of 5, 640x360).
    synth::FlightOptions fo;
    fo.frames = 5;
    fo.render.shadows = false;
    fo.render.supersampling = 1;
    const auto frames = synth::RenderFlight(fo, 1);
    WriteImage((root_ / "frame.png").string(), frames[2].image.view());
  }
  static void TearDownTestSuite() { fs::remove_all(root_); }

  void SetUp() override {
#ifndef SKYSWEEP_WITH_TORCH
    GTEST_SKIP() << "built without LibTorch";
#endif
    model_ = DefaultModelPath();
    if (model_.empty()) GTEST_SKIP() << "no shipped detector model";
    out_ = root_ / ::testing::UnitTest::GetInstance()->current_test_info()->name();
    fs::create_directories(out_);
  }

  DetectRequest Request() const {
    DetectRequest r;
    r.model_path = model_;
    r.image_path = (root_ / "frame.png").string();
    r.out_path = (out_ / "rois.json").string();
    r.overlay_path = (out_ / "overlay.png").string();
    return r;
  }

  static fs::path root_;
  std::string model_;
  fs::path out_;
};

fs::path DetectJobTest::root_;

TEST_F(DetectJobTest, WritesRoisMaskAndOverlay) {
  const DetectRunResult result = RunDetect(Request());
  ASSERT_GT(result.num_buildings, 0) << "no building found in a synthetic town frame";
  EXPECT_EQ(result.num_buildings, static_cast<int>(result.rois.rois.size()));
  EXPECT_EQ(result.out_path, (out_ / "rois.json").string());
  EXPECT_EQ(result.mask_path, (out_ / "rois_mask.png").string());  // the shipped model has masks
  EXPECT_EQ(result.overlay_path, (out_ / "overlay.png").string());

  const RoiList written = ReadRoiJson(result.out_path);
  EXPECT_EQ(written.image, "frame.png");
  EXPECT_EQ(written.width, 640);
  EXPECT_EQ(written.height, 360);
  ASSERT_EQ(written.rois.size(), result.rois.rois.size());
  // The mask holds exactly the rasterised outlines of the written RoIs.
  const cv::Mat mask = cv::imread(result.mask_path, cv::IMREAD_UNCHANGED);
  ASSERT_EQ(mask.type(), CV_16UC1);
  const ImageU16 expected = RasterizeOutlines(written.rois, written.width, written.height);
  ASSERT_EQ(mask.cols, expected.width());
  ASSERT_EQ(mask.rows, expected.height());
  for (int y = 0; y < mask.rows; ++y) {
    ASSERT_EQ(std::memcmp(mask.ptr<std::uint16_t>(y), &expected(0, y), mask.cols * 2), 0) << y;
  }
  int width = 0, height = 0;
  ReadImageSize(result.overlay_path, &width, &height);
  EXPECT_EQ(width, 640);
  EXPECT_EQ(height, 360);
}

TEST_F(DetectJobTest, OutlinesGivenBoxesIntoTheGivenMaskPath) {
  DetectRequest detect = Request();
  detect.overlay_path.clear();
  const DetectRunResult detected = RunDetect(detect);
  ASSERT_GT(detected.num_buildings, 0);

  DetectRequest outline = Request();
  outline.boxes_path = detected.out_path;
  outline.out_path = (out_ / "outlined.json").string();
  outline.mask_path = (out_ / "labels.png").string();
  const DetectRunResult outlined = RunDetect(outline);
  EXPECT_EQ(outlined.mask_path, outline.mask_path);
  EXPECT_TRUE(fs::exists(outline.mask_path));
  ASSERT_EQ(outlined.rois.rois.size(), detected.rois.rois.size());
  for (std::size_t i = 0; i < detected.rois.rois.size(); ++i) {
    const Roi& a = detected.rois.rois[i];
    const Roi& b = outlined.rois.rois[i];
    EXPECT_EQ(std::make_tuple(a.x0, a.y0, a.x1, a.y1), std::make_tuple(b.x0, b.y0, b.x1, b.y1));
  }
}

TEST_F(DetectJobTest, BoxesOfAnotherImageSizeAreRefusedAndNothingIsWritten) {
  RoiList other;
  other.image = "other.png";
  other.width = 320;
  other.height = 180;
  const std::string boxes = (out_ / "boxes.json").string();
  WriteRoiJson(boxes, other);
  DetectRequest r = Request();
  r.boxes_path = boxes;
  try {
    RunDetect(r);
    FAIL() << "boxes of a 320x180 image were accepted for a 640x360 one";
  } catch (const InputError& e) {
    EXPECT_THAT(e.what(), HasSubstr(boxes + ": boxes are for a 320x180 image"));
    EXPECT_THAT(e.what(), HasSubstr("frame.png is 640x360"));
  }
  EXPECT_FALSE(fs::exists(r.out_path));
  EXPECT_FALSE(fs::exists(out_ / "rois_mask.png"));
  EXPECT_FALSE(fs::exists(r.overlay_path));
}

TEST_F(DetectJobTest, FailedWriteLeavesNoneOfTheOutputs) {
  DetectRequest r = Request();
  r.overlay_path = (out_ / "missing_folder" / "overlay.png").string();  // written last
  EXPECT_THROW(RunDetect(r), InputError);
  EXPECT_FALSE(fs::exists(r.out_path));
  EXPECT_FALSE(fs::exists(out_ / "rois_mask.png"));
  for (const auto& entry : fs::directory_iterator(out_)) ADD_FAILURE() << entry.path();
}

TEST(DetectRequestTest, ValidateNamesTheField) {
  DetectRequest r;
  r.model_path = "m.skym";
  r.image_path = "i.png";
  EXPECT_EQ(r.Validate().message(), "out_path is required");
  r.out_path = "o.json";
  EXPECT_TRUE(r.Validate().empty());
  r.boxes_path = "b.json";
  r.detect.masks = false;
  EXPECT_EQ(r.Validate().field, "boxes_path");
  EXPECT_THAT(r.Validate().detail, HasSubstr("masks must be on"));
  r.detect.masks = true;
  r.detect.tile_width = 100;
  EXPECT_EQ(r.Validate().field, "detect.tile_height");  // the side that is missing
  EXPECT_THAT(r.Validate().detail, HasSubstr("must be > 0 when the other side is 100"));
  r.detect.tile_height = 32;
  EXPECT_EQ(r.Validate().field, "detect.tile_height");
  EXPECT_THAT(r.Validate().detail, HasSubstr("must be >= 64"));
  r.detect.tile_height = 0;
  // Invalid requests fail before the detector is loaded.
  r.detect.tile_width = 0;
  r.detect.score_threshold = 1.5f;
  try {
    RunDetect(r);
    FAIL() << "an invalid request ran";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "detect.score_threshold");
    EXPECT_EQ(e.detail(), "= 1.5 must be in [0, 1)");
  }
}

}  // namespace
}  // namespace skysweep::pipeline
