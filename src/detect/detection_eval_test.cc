// Detection evaluation: all-point AP against a hand-computed PR curve, ignored boxes, size
// ranges, and the PR curve's CSV form.
#include "skysweep/detect/detection_eval.h"

#include <gtest/gtest.h>

#include <cstddef>
#include <string>
#include <vector>

#include "detect_test_util.h"
#include "skysweep/core/error.h"

namespace skysweep::detect {
namespace {
using ::skysweep::detect::testing::R;

TEST(DetectionEvalTest, AllPointApHandComputed) {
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

TEST(DetectionEvalTest, IgnoredBoxesNeitherTpNorFp) {
  std::vector<GroundTruthImage> gt(1);
  gt[0].boxes = {R(0, 0, 10, 10), R(50, 50, 60, 60)};
  gt[0].ignore = {false, true};
  std::vector<std::vector<Roi>> det = {{R(50, 50, 60, 60, 0.9f), R(0, 0, 10, 10, 0.8f)}};
  EXPECT_NEAR(AveragePrecision(gt, det, 0.5, true), 1.0, 1e-12);
}

TEST(DetectionEvalTest, SizeRangesCountOnlyTheirBoxes) {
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

TEST(DetectionEvalTest, PrCurveCsvRoundTripAndErrors) {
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

}  // namespace
}  // namespace skysweep::detect
