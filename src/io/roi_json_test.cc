#include "skysweep/io/roi_json.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <filesystem>

#include "test_util.h"

namespace skysweep {
namespace {

namespace fs = std::filesystem;
using ::skysweep::testing::InputErrorOf;
using ::skysweep::testing::TempDir;
using ::skysweep::testing::WriteTextFile;
using ::testing::HasSubstr;

RoiList MakeList() {
  RoiList l;
  l.image = "0003.jpg";
  l.width = 640;
  l.height = 480;
  l.rois.push_back({10.25, 20.5, 100.125, 200.0, 0.875f, "building"});
  l.rois.push_back({0, 0, 640, 480, 0.1f, "roof"});
  l.rois.push_back({1.0 / 3.0, 2.0 / 7.0, 5.5, 6.5, 0.33f, "building"});
  return l;
}

TEST(RoiJsonTest, RoundTripIsExact) {
  TempDir tmp;
  const RoiList l = MakeList();
  WriteRoiJson(tmp / "r.json", l);
  const RoiList r = ReadRoiJson(tmp / "r.json");
  EXPECT_EQ(r.image, l.image);
  EXPECT_EQ(r.width, 640);
  EXPECT_EQ(r.height, 480);
  ASSERT_EQ(r.rois.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(r.rois[i].x0, l.rois[i].x0);
    EXPECT_EQ(r.rois[i].y0, l.rois[i].y0);
    EXPECT_EQ(r.rois[i].x1, l.rois[i].x1);
    EXPECT_EQ(r.rois[i].y1, l.rois[i].y1);
    EXPECT_EQ(r.rois[i].score, l.rois[i].score);
    EXPECT_EQ(r.rois[i].label, l.rois[i].label);
  }
  // The documented layout.
  const RoiList s = RoiListFromJsonString(
      R"({"image":"a.png","width":10,"height":8,"rois":[{"x0":1,"y0":2,"x1":3,"y1":4}]})",
      "inline");
  ASSERT_EQ(s.rois.size(), 1u);
  EXPECT_EQ(s.rois[0].x1, 3.0);
  EXPECT_EQ(s.rois[0].score, 1.0f);        // default
  EXPECT_EQ(s.rois[0].label, "building");  // default
  EXPECT_THAT(RoiListToJsonString(s), HasSubstr("\"rois\""));
}

TEST(RoiJsonTest, OutlineRoundTripsAndIsChecked) {
  RoiList l = MakeList();
  l.rois[0].outline = {{{10.25, 20.5}, {100.125, 20.5}, {55.5, 199.75}},
                       {{12, 30}, {14, 30}, {14, 32}, {12, 32}}};
  const RoiList r = RoiListFromJsonString(RoiListToJsonString(l), "inline");
  EXPECT_EQ(r.rois[0].outline, l.rois[0].outline);
  EXPECT_TRUE(r.rois[1].outline.empty());
  EXPECT_EQ(RoiListToJsonString(MakeList()).find("outline"), std::string::npos);
  auto parse = [](const std::string& outline) {
    return InputErrorOf([&] {
      RoiListFromJsonString(
          R"({"width":10,"height":8,"rois":[{"x0":1,"y0":2,"x1":3,"y1":4,"outline":)" + outline +
              "}]}",
          "f.json");
    });
  };
  EXPECT_THAT(parse("3"), HasSubstr("f.json: rois[0].outline must be an array of polygons"));
  EXPECT_THAT(parse("[[[1,2],[3]]]"), HasSubstr("rois[0].outline[0]: a vertex is not [x, y]"));
  EXPECT_THAT(parse("[[[1,2],[3,4]]]"), HasSubstr("outline 0 has 2 vertices"));
  EXPECT_THAT(parse("[[[1,2],[3,4],[30,4]]]"), HasSubstr("outline vertex (30,4) lies outside"));
}

TEST(RoiJsonTest, BuildingIdAndCarriedRoundTripAndAreChecked) {
  RoiList l;
  l.width = 10;
  l.height = 8;
  Roi a(1, 2, 3, 4);
  a.building_id = 7;
  a.carried = true;
  l.rois = {a, Roi(2, 2, 5, 5)};
  const std::string text = RoiListToJsonString(l);
  EXPECT_THAT(text, HasSubstr("\"building_id\": 7"));
  const RoiList r = RoiListFromJsonString(text, "inline");
  EXPECT_EQ(r.rois[0].building_id, 7);
  EXPECT_TRUE(r.rois[0].carried);
  EXPECT_EQ(r.rois[1].building_id, 0);  // absent = none
  EXPECT_FALSE(r.rois[1].carried);
  auto parse = [](const std::string& roi) {
    return InputErrorOf([&] {
      RoiListFromJsonString(R"({"width":10,"height":8,"rois":[)" + roi + "]}", "f.json");
    });
  };
  EXPECT_THAT(parse(R"({"x0":1,"y0":2,"x1":3,"y1":4,"building_id":-1})"),
              HasSubstr("f.json: rois[0].building_id must be a non-negative integer"));
  EXPECT_THAT(parse(R"({"x0":1,"y0":2,"x1":3,"y1":4,"building_id":1.5})"),
              HasSubstr("rois[0].building_id must be a non-negative integer"));
  EXPECT_THAT(parse(R"({"x0":1,"y0":2,"x1":3,"y1":4,"carried":1})"),
              HasSubstr("f.json: rois[0].carried must be true or false"));
}

TEST(RoiJsonTest, Errors) {
  TempDir tmp;
  EXPECT_THAT(InputErrorOf([&] { ReadRoiJson(tmp / "none.json"); }), HasSubstr("none.json"));
  WriteTextFile(tmp / "bad.json", "{\"image\": ");
  EXPECT_THAT(InputErrorOf([&] { ReadRoiJson(tmp / "bad.json"); }),
              HasSubstr("bad.json: invalid JSON"));
  auto parse = [](const std::string& text) {
    return InputErrorOf([&] { RoiListFromJsonString(text, "f.json"); });
  };
  EXPECT_THAT(
      parse(
          R"({"width":10,"height":8,"rois":[{"x0":1,"y0":2,"x1":3,"y1":4},{"x0":1,"y0":2,"y1":4}]})"),
      HasSubstr("f.json: rois[1].x1 is missing"));
  EXPECT_THAT(parse(R"({"width":10,"height":8,"rois":[{"x0":"1","y0":2,"x1":3,"y1":4}]})"),
              HasSubstr("rois[0].x0 must be a number"));
  EXPECT_THAT(parse(R"({"height":8,"rois":[]})"), HasSubstr("'width' is missing"));
  EXPECT_THAT(parse(R"({"width":-4,"height":8,"rois":[]})"), HasSubstr("positive integer"));
  EXPECT_THAT(parse(R"({"width":10,"height":8})"), HasSubstr("'rois'"));
  EXPECT_THAT(parse(R"([1,2])"), HasSubstr("JSON object"));
  // A number beyond double range is nlohmann's out_of_range, not a parse_error: still one line.
  EXPECT_THAT(parse(R"({"width":10,"height":8,"rois":[{"x0":1e999,"y0":2,"x1":3,"y1":4}]})"),
              HasSubstr("f.json: invalid JSON ("));
  // A score beyond float range is rejected before the (otherwise undefined) float cast.
  EXPECT_THAT(
      parse(R"({"width":10,"height":8,"rois":[{"x0":1,"y0":2,"x1":3,"y1":4,"score":1e300}]})"),
      HasSubstr("f.json: rois[0].score 1e+300 is not a finite float"));
  EXPECT_THAT(
      parse(R"({"width":10,"height":8,"rois":[{"x0":1,"y0":2,"x1":3,"y1":4,"score":-1e39}]})"),
      HasSubstr("rois[0].score -1e+39 is not a finite float"));
  // Outside the image / empty.
  EXPECT_THAT(parse(R"({"width":10,"height":8,"rois":[{"x0":1,"y0":2,"x1":11,"y1":4}]})"),
              HasSubstr("outside the 10x8 image"));
  EXPECT_THAT(parse(R"({"width":10,"height":8,"rois":[{"x0":-1,"y0":2,"x1":5,"y1":4}]})"),
              HasSubstr("outside"));
  EXPECT_THAT(parse(R"({"width":10,"height":8,"rois":[{"x0":3,"y0":2,"x1":3,"y1":4}]})"),
              HasSubstr("empty"));
  // A writer refuses invalid boxes and leaves no file.
  RoiList l = MakeList();
  l.rois[1].x1 = 700;
  EXPECT_THAT(InputErrorOf([&] { WriteRoiJson(tmp / "w.json", l); }), HasSubstr("outside"));
  EXPECT_FALSE(fs::exists(tmp.path() / "w.json"));
}

TEST(RoiOverlayTest, DrawsBoxesAndLeavesTheRestAlone) {
  ImageU8 gray(200, 150, 1);
  gray.Fill(90);
  const std::vector<Roi> rois = {{50, 60, 120, 130, 0.87f, "building"}};
  const ImageU8 out = DrawRoiOverlay(gray, rois);
  ASSERT_EQ(out.channels(), 3);
  ASSERT_EQ(out.width(), 200);
  ASSERT_EQ(out.height(), 150);
  // Left edge of the box is drawn in the box colour (red dominant).
  EXPECT_GT(out(50, 100, 0), 200);
  EXPECT_LT(out(50, 100, 1), 100);
  // Box interior (away from the label) and far corner are untouched gray.
  for (int c = 0; c < 3; ++c) {
    EXPECT_EQ(out(85, 110, c), 90);
    EXPECT_EQ(out(195, 5, c), 90);
  }
  // A label was rendered just above the box.
  int changed = 0;
  for (int y = 30; y < 60; ++y)
    for (int x = 50; x < 150; ++x) changed += out(x, y, 0) != 90;
  EXPECT_GT(changed, 50);
}

}  // namespace
}  // namespace skysweep
