// The annotation readers (COCO, VOC, Cityscapes, box CSV) on small files: boxes, ignore flags,
// outlines, the COCO writer's round trip, and one-line errors that name the file and the field.
#include "skysweep/detect/datasets.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "skysweep/core/error.h"
#include "test_util.h"

namespace skysweep::detect {
namespace {
namespace fs = std::filesystem;
using ::skysweep::testing::InputErrorOf;
using ::testing::HasSubstr;

// A temporary folder for the annotation files each test writes.
class AnnotationFilesTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("skysweep_datasets_test_" + std::to_string(::getpid()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string Write(const std::string& name, const std::string& text) {
    const fs::path p = dir_ / name;
    fs::create_directories(p.parent_path());
    std::ofstream(p) << text;
    return p.string();
  }
  fs::path dir_;
};

TEST_F(AnnotationFilesTest, CocoReader) {
  const std::string path = Write("ann.json", R"({
    "images": [{"id": 7, "file_name": "a.png", "width": 100, "height": 50},
               {"id": 8, "file_name": "b.png", "width": 20, "height": 20}],
    "categories": [{"id": 1, "name": "building"}, {"id": 2, "name": "tree"}],
    "annotations": [{"id": 1, "image_id": 7, "category_id": 1, "bbox": [10, 5, 20, 10],
                     "segmentation": [[10, 5, 30, 5, 20, 15], [1, 2]]},
                    {"id": 2, "image_id": 7, "category_id": 1, "bbox": [90, 40, 20, 20], "iscrowd": 1},
                    {"id": 3, "image_id": 7, "category_id": 2, "bbox": [0, 0, 5, 5]}]})");
  const auto all = ReadCocoDataset(path);
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(all[0].boxes.size(), 3u);
  const auto s = ReadCocoDataset(path, "/imgs", {"building"});
  ASSERT_EQ(s[0].boxes.size(), 2u);
  EXPECT_EQ(s[0].image_path, "/imgs/a.png");
  EXPECT_DOUBLE_EQ(s[0].boxes[0].x1, 30);
  EXPECT_DOUBLE_EQ(s[0].boxes[0].y1, 15);
  EXPECT_FALSE(s[0].ignore[0]);
  EXPECT_TRUE(s[0].ignore[1]);
  EXPECT_DOUBLE_EQ(s[0].boxes[1].x1, 100);  // clipped
  EXPECT_TRUE(s[1].boxes.empty());
  // The polygon segmentation is the outline (the 1-vertex polygon is skipped).
  ASSERT_EQ(s[0].boxes[0].outline.size(), 1u);
  EXPECT_EQ(s[0].boxes[0].outline[0], (Polygon{{10, 5}, {30, 5}, {20, 15}}));
  EXPECT_TRUE(s[0].boxes[1].outline.empty());
  // Round trip through the writer.
  const std::string back = Write("back.json", SamplesToCocoJson(s));
  const auto s2 = ReadCocoDataset(back, "/imgs");
  ASSERT_EQ(s2[0].boxes.size(), 2u);
  EXPECT_TRUE(s2[0].ignore[1]);
  EXPECT_EQ(s2[0].boxes[0].outline, s[0].boxes[0].outline);
  EXPECT_THAT(InputErrorOf([&] {
                ReadCocoDataset(Write("seg.json", R"({"images": [{"id": 1, "file_name": "a.png",
                    "width": 9, "height": 9}], "annotations": [{"image_id": 1,
                    "bbox": [1, 1, 2, 2], "segmentation": [[1, "x", 2, 2, 3, 3]]}]})"));
              }),
              HasSubstr("annotations[0].segmentation[0] must be a number"));
  EXPECT_THROW(ReadCocoDataset(Write("bad.json", R"({"images": [{"id": 1}]})")), InputError);
}

TEST_F(AnnotationFilesTest, VocReader) {
  Write("Annotations/000001.xml", R"(<?xml version="1.0"?>
<!-- a comment -->
<annotation>
  <folder>VOC</folder><filename>000001.jpg</filename>
  <size><width>353</width><height>500</height><depth>3</depth></size>
  <object><name>building</name><difficult>0</difficult>
    <bndbox><xmin>48</xmin><ymin>240</ymin><xmax>195</xmax><ymax>371</ymax></bndbox></object>
  <object><name>person</name><bndbox><xmin>8</xmin><ymin>12</ymin><xmax>352</xmax><ymax>498</ymax></bndbox></object>
  <object><name>building</name><difficult>1</difficult>
    <bndbox><xmin>1</xmin><ymin>1</ymin><xmax>10</xmax><ymax>10</ymax></bndbox></object>
</annotation>)");
  const auto v = ReadVocDataset((dir_ / "Annotations").string(), "/jpg", {"building"});
  ASSERT_EQ(v.size(), 1u);
  EXPECT_EQ(v[0].image_path, "/jpg/000001.jpg");
  EXPECT_EQ(v[0].width, 353);
  ASSERT_EQ(v[0].boxes.size(), 2u);
  EXPECT_DOUBLE_EQ(v[0].boxes[0].x0, 47);
  EXPECT_DOUBLE_EQ(v[0].boxes[0].x1, 195);
  EXPECT_TRUE(v[0].ignore[1]);
  EXPECT_DOUBLE_EQ(v[0].boxes[1].x0, 0);
  EXPECT_THROW(ReadVocAnnotation(Write("bad.xml", "<annotation><size></annotation>"), ""),
               InputError);
}

TEST_F(AnnotationFilesTest, VocHostileInputGivesOneLineErrors) {
  // 100000 nested elements: the parser must not recurse into a stack overflow.
  std::string deep = "<annotation>";
  for (int i = 0; i < 100000; ++i) deep += "<a>";
  for (int i = 0; i < 100000; ++i) deep += "</a>";
  deep += "<filename>x.jpg</filename><size><width>4</width><height>4</height></size></annotation>";
  EXPECT_EQ(ReadVocAnnotation(Write("deep.xml", deep), "").width, 4);
  std::string open_only = "<annotation>";
  for (int i = 0; i < 100000; ++i) open_only += "<a>";
  EXPECT_THAT(InputErrorOf([&] { ReadVocAnnotation(Write("open.xml", open_only), ""); }),
              ::testing::StartsWith(dir_.string() + "/open.xml:1: XML: "));
  const auto voc = [&](const std::string& size) {
    return Write("s.xml",
                 "<annotation><filename>x.jpg</filename><size>" + size + "</size></annotation>");
  };
  EXPECT_THAT(
      InputErrorOf([&] { ReadVocAnnotation(voc("<width>1e12</width><height>5</height>"), ""); }),
      HasSubstr("s.xml: <size><width>: 1e12 is not an image size"));
  EXPECT_THAT(
      InputErrorOf([&] { ReadVocAnnotation(voc("<width>64.5</width><height>5</height>"), ""); }),
      HasSubstr("<size><width>: 64.5 is not an image size"));
  EXPECT_THAT(InputErrorOf([&] { ReadVocAnnotation(voc("<width>64</width>"), ""); }),
              HasSubstr("<size><height>: expected a number, got ''"));
  EXPECT_THAT(InputErrorOf([&] { ReadVocAnnotation(Write("r.xml", "<root/>"), ""); }),
              HasSubstr("r.xml: root element is <root>"));
}

TEST_F(AnnotationFilesTest, CocoAndCityscapesRangeAndTypeErrorsNameTheFile) {
  const auto coco = [&](const std::string& image, const std::string& ann = "") {
    const std::string path =
        Write("c.json", R"({"images": [)" + image + R"(], "annotations": [)" + ann + "]}");
    return InputErrorOf([&] { ReadCocoDataset(path); });
  };
  const std::string ok_image = R"({"id": 1, "file_name": "a.png", "width": 64, "height": 48})";
  EXPECT_THAT(coco(R"({"id": 1, "file_name": "a.png", "width": 1e12, "height": 48})"),
              HasSubstr("c.json: images[0].width 1e+12 is not an integer in 1..1048576"));
  EXPECT_THAT(coco(R"({"id": 1, "file_name": "a.png", "width": "640", "height": 48})"),
              HasSubstr("c.json: images[0].width must be an integer, is string"));
  EXPECT_THAT(coco(R"({"id": 1, "file_name": "a.png", "width": 64, "height": -3})"),
              HasSubstr("c.json: images[0].height -3 is outside 1..1048576"));
  EXPECT_THAT(coco(R"({"id": 1e300, "file_name": "a.png", "width": 64, "height": 48})"),
              HasSubstr("c.json: images[0].id 1e+300 is not an integer"));
  EXPECT_THAT(coco(ok_image, R"({"image_id": 1, "bbox": [0, 0, 4, 4], "iscrowd": 1e30})"),
              HasSubstr("c.json: annotations[0].iscrowd 1e+30 is not an integer"));
  EXPECT_THAT(coco(ok_image, R"({"image_id": 1, "bbox": [0, "0", 4, 4]})"),
              HasSubstr("c.json: annotations[0].bbox[1] must be a number, is string"));
  // A type error no explicit check covers still names the file.
  EXPECT_THAT(coco(R"({"id": 1, "file_name": 7, "width": 64, "height": 48})"),
              HasSubstr("c.json: images[0].file_name must be a string"));
  const std::string cats =
      Write("k.json", R"({"images": [], "categories": [{"id": 1, "name": 5}]})");
  EXPECT_THAT(InputErrorOf([&] { ReadCocoDataset(cats); }),
              HasSubstr("k.json: unexpected JSON content"));

  const auto city = [&](const std::string& body) {
    const std::string path = Write("p.json", body);
    return InputErrorOf([&] { ReadCityscapesPolygons(path, "img.png"); });
  };
  // Found by fuzz_cityscapes: a number beyond double range made nlohmann throw out_of_range,
  // which escaped the parse_error handler.
  EXPECT_THAT(city(R"({"imgHeight": 102e5555555555, "imgWidth": 10, "objects": []})"),
              HasSubstr("p.json: invalid JSON: "));
  EXPECT_THAT(city(R"({"imgWidth": 1e12, "imgHeight": 10, "objects": []})"),
              HasSubstr("p.json: imgWidth 1e+12 is not an integer"));
  EXPECT_THAT(city(R"({"imgWidth": 0, "imgHeight": 10, "objects": []})"),
              HasSubstr("p.json: imgWidth 0 is outside"));
  EXPECT_THAT(
      city(
          R"({"imgWidth": 10, "imgHeight": 10, "objects": [{"label": "building", "polygon": [[1, "2"]]}]})"),
      HasSubstr("p.json: objects[0].polygon y must be a number"));
  EXPECT_THAT(
      city(R"({"imgWidth": 10, "imgHeight": 10, "objects": [{"label": 3, "polygon": [[1, 2]]}]})"),
      HasSubstr("p.json: unexpected JSON content"));
}

TEST_F(AnnotationFilesTest, CityscapesReader) {
  Write("gtFine/aachen/aachen_000000_000019_gtFine_polygons.json", R"({
    "imgHeight": 1024, "imgWidth": 2048,
    "objects": [{"label": "building", "polygon": [[10, 20], [110, 25], [60, 220]]},
                {"label": "road", "polygon": [[0, 0], [5, 5], [0, 5]]},
                {"label": "buildinggroup", "polygon": [[2000, 1000], [2100, 1030], [2010, 1010]]}]})");
  const auto c = ReadCityscapesDataset((dir_ / "gtFine").string(), "/left");
  ASSERT_EQ(c.size(), 1u);
  EXPECT_EQ(c[0].image_path, "/left/aachen/aachen_000000_000019_leftImg8bit.png");
  ASSERT_EQ(c[0].boxes.size(), 2u);
  EXPECT_DOUBLE_EQ(c[0].boxes[0].x0, 10);
  EXPECT_DOUBLE_EQ(c[0].boxes[0].x1, 111);
  EXPECT_DOUBLE_EQ(c[0].boxes[0].y1, 221);
  EXPECT_TRUE(c[0].ignore[1]);
  EXPECT_DOUBLE_EQ(c[0].boxes[1].x1, 2048);
}

TEST_F(AnnotationFilesTest, BoxCsvRegions) {
  const std::string csv = Write("b.csv",
                                "component_id,xmin,ymin,xmax,ymax,area_px,touches_border\n"
                                "1,0,0,90,60,2751,1\n"
                                "2,284,0,297,5,37,1\n"
                                "3,480,10,560,40,2000,0\n"  // centre x 520 -> right region, clipped
                                "4,600,600,700,700,5000,0\n");
  const std::vector<PixelRect> regions = {
      {0, 0, 500, 500}, {500, 0, 1000, 500}, {500, 500, 1000, 1000}};
  const auto s = ReadBoxCsvRegions(csv, "img.tif", regions, 50);
  ASSERT_EQ(s.size(), 3u);
  ASSERT_EQ(s[0].boxes.size(), 1u);  // tiny fragment dropped
  ASSERT_EQ(s[1].boxes.size(), 1u);
  EXPECT_DOUBLE_EQ(s[1].boxes[0].x0, 0);
  EXPECT_DOUBLE_EQ(s[1].boxes[0].x1, 60);
  ASSERT_EQ(s[2].boxes.size(), 1u);
  EXPECT_DOUBLE_EQ(s[2].boxes[0].x0, 100);
  EXPECT_EQ(s[2].crop, (PixelRect{500, 500, 1000, 1000}));
}

}  // namespace
}  // namespace skysweep::detect
