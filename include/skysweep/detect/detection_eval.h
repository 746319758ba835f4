// Detection accuracy: average precision at IoU 0.5 with the all-point interpolated PR curve of
// PASCAL VOC 2010+ (Everingham et al.), and COCO-style AP averaged over IoU 0.50:0.05:0.95 with
// COCO's 101-point recall sampling. Matching is greedy by descending score per image as in both
// reference implementations; a detection matched to an ignored (crowd / ignore-flagged) ground
// truth box counts neither as true nor as false positive. Single class ("building").
#pragma once

#include <string>
#include <vector>

#include "skysweep/core/roi.h"

namespace skysweep::detect {

struct GroundTruthImage {
  std::vector<Roi> boxes;
  std::vector<bool> ignore;  // same size as boxes, or empty (= none ignored)
};

struct PrecisionRecall {
  std::vector<double> recall;     // after each detection in descending score order
  std::vector<double> precision;  // same size
  std::vector<float> score;       // the score of that detection
};

struct DetectionEvalResult {
  double ap50 = 0;                      // VOC all-point AP at IoU 0.5
  double ap75 = 0;                      // VOC all-point AP at IoU 0.75
  double coco_ap = 0;                   // mean over IoU 0.50:0.05:0.95 of the 101-point AP
  std::vector<double> coco_ap_per_iou;  // 10 entries, IoU 0.50, 0.55, ..., 0.95
  int num_ground_truth = 0;             // not ignored
  int num_detections = 0;
  PrecisionRecall pr50;  // PR curve at IoU 0.5
};

// `detections[i]` are the detections of image i (Roi::score used), `ground_truth[i]` its boxes.
DetectionEvalResult EvaluateDetections(const std::vector<GroundTruthImage>& ground_truth,
                                       const std::vector<std::vector<Roi>>& detections);

// The same measures with mask IoU (COCO's "segm" evaluation): the mask of a detection or a
// ground-truth box is the pixels of its outline (Roi::outline, pixel centres inside), or of its
// box when it has none. Ground-truth outlines may extend beyond their boxes.
DetectionEvalResult EvaluateMasks(const std::vector<GroundTruthImage>& ground_truth,
                                  const std::vector<std::vector<Roi>>& detections);

// COCO's size-range evaluation on the long side of the boxes at the network input (`scales[i]` =
// network / image pixels of image i): ground truth outside [lo, hi) is ignored, and a detection
// outside it is dropped unless it overlaps (IoU >= 0.5) a ground-truth box inside it (the
// pycocotools rule that unmatched detections outside the range do not count).
DetectionEvalResult EvaluateDetectionsInSizeRange(const std::vector<GroundTruthImage>& ground_truth,
                                                  const std::vector<std::vector<Roi>>& detections,
                                                  const std::vector<double>& scales, double lo,
                                                  double hi);
// AP of one IoU threshold. `all_point` = VOC all-point interpolation; otherwise COCO 101 points.
double AveragePrecision(const std::vector<GroundTruthImage>& ground_truth,
                        const std::vector<std::vector<Roi>>& detections, double iou_threshold,
                        bool all_point, PrecisionRecall* pr = nullptr);

// VOC all-point area under a PR curve (precision made monotone from the right).
double AllPointAp(const std::vector<double>& recall, const std::vector<double>& precision);

// metrics.json text and the PR curve as CSV ("recall,precision,score").
std::string EvalResultToJson(const DetectionEvalResult& result);
std::string PrCurveToCsv(const PrecisionRecall& pr);
// Reads that CSV back (header line, then recall,precision,score rows with recall non-decreasing and
// values in [0, 1]); `source` names it in the one-line error for malformed text.
PrecisionRecall PrCurveFromCsv(const std::string& text, const std::string& source);

}  // namespace skysweep::detect
