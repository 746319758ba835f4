// Tests of the LibTorch-free detector parts: Soft-NMS, anchors / box coding, AP, data readers.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "io/io_test_util.h"
#include "skysweep/core/error.h"
#include "skysweep/detect/box_coding.h"
#include "skysweep/detect/datasets.h"
#include "skysweep/detect/detection_eval.h"
#include "skysweep/detect/detector.h"
#include "skysweep/detect/soft_nms.h"
#include "skysweep/detect/training.h"

namespace skysweep::detect {
namespace {
namespace fs = std::filesystem;
using ::skysweep::testing::InputErrorOf;
using ::testing::HasSubstr;

Roi R(double x0, double y0, double x1, double y1, float s = 1) {
  return Roi{x0, y0, x1, y1, s, "building"};
}

// Three boxes: B (0.8) overlaps A (0.9) with IoU 50/150 = 1/3 >= 0.3; C is disjoint.
TEST(SoftNms, LinearHandComputed) {
  std::vector<Roi> boxes = {R(0, 0, 10, 10, 0.9f), R(5, 0, 15, 10, 0.8f),
                            R(100, 100, 110, 110, 0.7f)};
  const auto out = SoftNms(boxes, SoftNmsOptions{});
  ASSERT_EQ(out.size(), 3u);
  EXPECT_FLOAT_EQ(out[0].score, 0.9f);
  EXPECT_FLOAT_EQ(out[1].score, 0.7f);  // C untouched
  // B: 0.8 * (1 - 1/3) = 0.5333
  EXPECT_NEAR(out[2].score, 0.8 * (2.0 / 3.0), 1e-6);
  EXPECT_DOUBLE_EQ(out[2].x0, 5);
}

TEST(SoftNms, LinearBelowThresholdUntouchedAndCascade) {
  // IoU(A, B) = 20/180 = 0.111 < 0.3: unchanged. IoU(A, C) = 1 (same box): C -> 0 -> dropped.
  std::vector<Roi> boxes = {R(0, 0, 10, 10, 0.9f), R(8, 0, 18, 10, 0.6f), R(0, 0, 10, 10, 0.5f)};
  const auto out = SoftNms(boxes, SoftNmsOptions{});
  ASSERT_EQ(out.size(), 2u);
  EXPECT_FLOAT_EQ(out[1].score, 0.6f);
}

TEST(SoftNms, GaussianAndHard) {
  std::vector<Roi> boxes = {R(0, 0, 10, 10, 0.9f), R(5, 0, 15, 10, 0.8f)};
  SoftNmsOptions g;
  g.method = NmsMethod::kGaussian;
  g.sigma = 0.5;
  auto out = SoftNms(boxes, g);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_NEAR(out[1].score, 0.8 * std::exp(-(1.0 / 9.0) / 0.5), 1e-6);
  SoftNmsOptions h;
  h.method = NmsMethod::kHard;
  out = SoftNms(boxes, h);
  ASSERT_EQ(out.size(), 1u);
  h.iou_threshold = 0.5;
  EXPECT_EQ(SoftNms(boxes, h).size(), 2u);
  EXPECT_EQ(NmsMethodFromString("gaussian"), NmsMethod::kGaussian);
  EXPECT_THROW(NmsMethodFromString("x"), InputError);
  SoftNmsOptions bad;
  bad.iou_threshold = 0;
  EXPECT_FALSE(bad.Validate().empty());
}

TEST(HardNmsSorted, Basic) {
  const float b[] = {0, 0, 10, 10, 1, 0, 11, 10, 20, 20, 30, 30, 0, 0, 10, 9};
  const auto keep = HardNmsSorted(b, 4, 0.7f, 0);
  EXPECT_EQ(keep, (std::vector<int>{0, 2}));
  EXPECT_EQ(HardNmsSorted(b, 4, 0.7f, 1), (std::vector<int>{0}));
}

TEST(Anchors, LayoutAndSizes) {
  AnchorOptions o;
  o.scales = {2, 8};
  o.ratios = {0.5f, 1, 2};
  const auto a = GenerateAnchors(o, 3, 2);
  ASSERT_EQ(a.size(), 3u * 2u * 6u);
  // cell (x=1, y=1), ratio 1 (index 1), scale 8 (index 1): a = 1*2+1 = 3
  const Box& b = a[(1 * 3 + 1) * 6 + 3];
  EXPECT_FLOAT_EQ(0.5f * (b[0] + b[2]), 24);
  EXPECT_FLOAT_EQ(0.5f * (b[1] + b[3]), 24);
  EXPECT_FLOAT_EQ(b[2] - b[0], 128);
  // ratio 2 = h/w: area kept, h = 2 w
  const Box& c = a[4];
  EXPECT_NEAR((c[2] - c[0]) * (c[3] - c[1]), 32.0f * 32.0f, 1e-2);
  EXPECT_NEAR((c[3] - c[1]) / (c[2] - c[0]), 2.0f, 1e-5);
}

TEST(BoxCoding, RoundTrip) {
  const Box anchor = {10, 20, 74, 52};
  const std::array<float, 4> w1 = {1, 1, 1, 1}, w2 = {10, 10, 5, 5};
  for (const Box& box : {Box{12, 18, 80, 60}, Box{0, 0, 5, 7}, Box{30, 30, 300, 90}}) {
    for (const auto& w : {w1, w2}) {
      const Box back = DecodeBox(EncodeBox(box, anchor, w), anchor, w);
      for (int k = 0; k < 4; ++k) EXPECT_NEAR(back[k], box[k], 1e-3);
    }
  }
  const Delta d = EncodeBox({10, 20, 74, 52}, anchor, w1);
  for (float v : d) EXPECT_NEAR(v, 0, 1e-6);
  const Delta e = EncodeBox({42, 20, 106, 52}, anchor, w1);
  EXPECT_NEAR(e[0], 0.5, 1e-6);
  EXPECT_NEAR(BoxIoU({0, 0, 10, 10}, {5, 0, 15, 10}), 1.0f / 3.0f, 1e-6);
}

TEST(Eval, AllPointApHandComputed) {
  // GT: 2 boxes in image 0, 1 in image 1. Detections by score: TP, FP, TP, (dup) FP, TP
  std::vector<GroundTruthImage> gt(2);
  gt[0].boxes = {R(0, 0, 10, 10), R(20, 20, 30, 30)};
  gt[1].boxes = {R(0, 0, 10, 10)};
  std::vector<std::vector<Roi>> det(2);
  det[0] = {R(0, 0, 10, 10, 0.9f), R(50, 50, 60, 60, 0.8f), R(0, 0, 10, 11, 0.6f),
            R(20, 20, 30, 31, 0.5f)};
  det[1] = {R(1, 0, 10, 10, 0.7f)};
  PrecisionRecall pr;
  const double ap = AveragePrecision(gt, det, 0.5, true, &pr);
  // Order: 0.9 TP (1/3, 1), 0.8 FP (1/3, 1/2), 0.7 TP (2/3, 2/3), 0.6 FP dup (2/3, 1/2), 0.5 TP (1,
  // 3/5)
  ASSERT_EQ(pr.recall.size(), 5u);
  EXPECT_NEAR(pr.precision[4], 0.6, 1e-12);
  // Monotone precision: r<=1/3: 1; r<=2/3: 2/3; r<=1: 3/5
  EXPECT_NEAR(ap, 1.0 / 3 + (1.0 / 3) * (2.0 / 3) + (1.0 / 3) * 0.6, 1e-12);
  const auto res = EvaluateDetections(gt, det);
  EXPECT_NEAR(res.ap50, ap, 1e-12);
  EXPECT_EQ(res.num_ground_truth, 3);
  EXPECT_EQ(res.coco_ap_per_iou.size(), 10u);
  EXPECT_LE(res.coco_ap, res.ap50 + 1e-9);
  // Perfect detections: AP 1 everywhere.
  std::vector<std::vector<Roi>> perfect = {gt[0].boxes, gt[1].boxes};
  const auto p = EvaluateDetections(gt, perfect);
  EXPECT_NEAR(p.ap50, 1.0, 1e-12);
  EXPECT_NEAR(p.coco_ap, 1.0, 1e-12);
}

TEST(Eval, IgnoredBoxesNeitherTpNorFp) {
  std::vector<GroundTruthImage> gt(1);
  gt[0].boxes = {R(0, 0, 10, 10), R(50, 50, 60, 60)};
  gt[0].ignore = {false, true};
  std::vector<std::vector<Roi>> det = {{R(50, 50, 60, 60, 0.9f), R(0, 0, 10, 10, 0.8f)}};
  EXPECT_NEAR(AveragePrecision(gt, det, 0.5, true), 1.0, 1e-12);
}

TEST(Eval, SizeRangesCountOnlyTheirBoxes) {
  // Image 0 at scale 0.5: a 40 px box (20 px at the network: small) and a 200 px one (100:
  // large); image 1 at scale 1: a 50 px box (medium).
  const std::vector<GroundTruthImage> gt = {{{Roi(0, 0, 40, 30), Roi(100, 100, 300, 250)}, {}},
                                            {{Roi(10, 10, 60, 40)}, {}}};
  const std::vector<std::vector<Roi>> dets = {
      {Roi(0, 0, 40, 30, 0.9f), Roi(500, 500, 540, 520, 0.8f)},   // a hit, a small false positive
      {Roi(10, 10, 60, 40, 0.7f), Roi(200, 0, 400, 200, 0.6f)}};  // a hit, a large false positive
  const std::vector<double> scales = {0.5, 1.0};
  const DetectionEvalResult small = EvaluateDetectionsInSizeRange(gt, dets, scales, 0, 32);
  EXPECT_EQ(small.num_ground_truth, 1);
  EXPECT_EQ(small.num_detections, 2);  // the hit and the small false positive
  EXPECT_NEAR(small.ap50, 1.0, 1e-9);  // the hit scores higher than the false positive
  const DetectionEvalResult medium = EvaluateDetectionsInSizeRange(gt, dets, scales, 32, 96);
  EXPECT_EQ(medium.num_ground_truth, 1);
  EXPECT_EQ(medium.num_detections, 1);
  EXPECT_NEAR(medium.ap50, 1.0, 1e-9);
  const DetectionEvalResult large = EvaluateDetectionsInSizeRange(gt, dets, scales, 96, 1e9);
  EXPECT_EQ(large.num_ground_truth, 1);
  EXPECT_EQ(large.num_detections, 1);  // the 200 px false positive; the large box is missed
  EXPECT_NEAR(large.ap50, 0.0, 1e-9);
}

TEST(Eval, PrCurveCsvRoundTripAndErrors) {
  PrecisionRecall pr;
  pr.recall = {0.25, 0.5, 0.5, 0.75};
  pr.precision = {1.0, 1.0, 2.0 / 3, 0.75};
  pr.score = {0.9f, 0.8f, 0.7f, 0.6f};
  const PrecisionRecall back = PrCurveFromCsv(PrCurveToCsv(pr), "t.csv");
  ASSERT_EQ(back.recall.size(), 4u);
  for (std::size_t i = 0; i < 4; ++i) {
    EXPECT_NEAR(back.recall[i], pr.recall[i], 1e-6);
    EXPECT_NEAR(back.precision[i], pr.precision[i], 1e-6);
    EXPECT_NEAR(back.score[i], pr.score[i], 1e-6);
  }
  EXPECT_NEAR(AllPointAp(back.recall, back.precision), AllPointAp(pr.recall, pr.precision), 1e-6);
  EXPECT_THROW(PrCurveFromCsv("a,b\n", "t"), InputError);  // header
  EXPECT_THROW(PrCurveFromCsv("recall,precision,score\n0.5;1;0.9\n", "t"),
               InputError);  // separator
  EXPECT_THROW(PrCurveFromCsv("recall,precision,score\n0.5,1.5,0.9\n", "t"), InputError);  // range
  EXPECT_THROW(PrCurveFromCsv("recall,precision,score\n0.5,nan,0.9\n", "t"), InputError);  // finite
  EXPECT_THROW(PrCurveFromCsv("recall,precision,score\n0.5,1,0.9\n0.25,1,0.8\n", "t"), InputError);
  try {
    PrCurveFromCsv("recall,precision,score\n0.5,1,0.9\nx\n", "c.csv");
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("c.csv:3"), std::string::npos) << e.what();
  }
}

TEST(Eval, PrCurvesPlotDrawsEachCurveInItsColour) {
  PrecisionRecall high, low;
  for (int i = 1; i <= 20; ++i) {
    high.recall.push_back(i / 20.0);
    high.precision.push_back(0.95);
    high.score.push_back(1.0f - i / 40.0f);
    low.recall.push_back(i / 40.0);
    low.precision.push_back(0.3);
    low.score.push_back(1.0f - i / 40.0f);
  }
  const ImageU8 plot = DrawPrCurves({{"high", high}, {"low", low}}, "two", 640, 480);
  ASSERT_EQ(plot.width(), 640);
  // Curve pixels at recall 0.25: red near precision 0.95, blue near 0.3 (the axes of pr_plot.cc).
  auto near_colour = [&](double recall, double precision, int r, int g, int b) {
    const int x = 60 + static_cast<int>(recall * 560 + 0.5),
              y = 40 + static_cast<int>((1 - precision) * 390 + 0.5);
    for (int dy = -2; dy <= 2; ++dy)
      if (std::abs(plot(x, y + dy, 0) - r) < 40 && std::abs(plot(x, y + dy, 1) - g) < 40 &&
          std::abs(plot(x, y + dy, 2) - b) < 40)
        return true;
    return false;
  };
  EXPECT_TRUE(near_colour(0.25, 0.95, 200, 40, 40));
  EXPECT_TRUE(near_colour(0.25, 0.3, 40, 80, 200));
  EXPECT_FALSE(near_colour(0.25, 0.6, 200, 40, 40));
  EXPECT_THROW(DrawPrCurves({}, "none"), InputError);
}

class Fixture : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("skysweep_detect_core_" + std::to_string(::getpid()));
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

TEST_F(Fixture, CocoReader) {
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

TEST_F(Fixture, VocReader) {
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

TEST_F(Fixture, VocHostileInputGivesOneLineErrors) {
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

TEST_F(Fixture, CocoAndCityscapesRangeAndTypeErrorsNameTheFile) {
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

TEST(Options, JsonIntegersAndFloatsAreRangeCheckedBeforeConversion) {
  EXPECT_EQ(InputErrorOf([] { DetectorConfig::FromJson(R"({"pool_size": 1e300})", "cfg.json"); }),
            "cfg.json: pool_size: 1e+300 is not an integer in -2147483648..2147483647");
  EXPECT_EQ(InputErrorOf([] {
              DetectorConfig::FromJson(R"({"box_weights": [1, 1, 1e300, 1]})", "cfg.json");
            }),
            "cfg.json: box_weights: 1e+300 is not a finite float");
  EXPECT_EQ(InputErrorOf([] { TrainOptions::FromJson(R"({"seed": -3})", "t.json"); }),
            "t.json: seed: -3 must not be negative");
  EXPECT_EQ(InputErrorOf([] { DatasetSpecFromJson(R"({"tile": [1e20, 5]})", "d.json"); }),
            "d.json: tile: 1e+20 is not an integer in -2147483648..2147483647");
}

TEST_F(Fixture, CityscapesReader) {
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

TEST_F(Fixture, BoxCsvRegions) {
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
