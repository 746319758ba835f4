// AP@0.5 with VOC all-point interpolation and COCO AP@[.5:.95] (101 recall points). Greedy
// matching per image in descending score order, as the VOC devkit and pycocotools do; a
// detection whose best match is an ignored ground truth box is discarded (neither TP nor FP).
// Deviation from pycocotools: no area ranges and no maxDets cap (all detections count).
#include "skysweep/detect/detection_eval.h"

#include <algorithm>
#include <cmath>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <numeric>
#include <sstream>

#include "skysweep/core/error.h"
#include "skysweep/io/roi_mask.h"

namespace skysweep::detect {

double AllPointAp(const std::vector<double>& recall, const std::vector<double>& precision) {
  std::vector<double> mrec = {0.0}, mpre = {0.0};
  mrec.insert(mrec.end(), recall.begin(), recall.end());
  mpre.insert(mpre.end(), precision.begin(), precision.end());
  mrec.push_back(1.0);
  mpre.push_back(0.0);
  for (int i = static_cast<int>(mpre.size()) - 2; i >= 0; --i)
    mpre[i] = std::max(mpre[i], mpre[i + 1]);
  double ap = 0;
  for (std::size_t i = 1; i < mrec.size(); ++i) ap += (mrec[i] - mrec[i - 1]) * mpre[i];
  return ap;
}

namespace {
double CocoAp(const std::vector<double>& recall, const std::vector<double>& precision) {
  std::vector<double> pre = precision;
  for (int i = static_cast<int>(pre.size()) - 2; i >= 0; --i) pre[i] = std::max(pre[i], pre[i + 1]);
  double sum = 0;
  for (int t = 0; t <= 100; ++t) {
    const double r = t / 100.0;
    const auto it = std::lower_bound(recall.begin(), recall.end(), r - 1e-12);
    if (it != recall.end()) sum += pre[it - recall.begin()];
  }
  return sum / 101.0;
}
}  // namespace

namespace {

// IoU of every detection (rows) with every ground-truth box (columns) of one image.
using IouMatrix = std::vector<std::vector<double>>;

IouMatrix BoxIous(const GroundTruthImage& g, const std::vector<Roi>& dets) {
  IouMatrix m(dets.size(), std::vector<double>(g.boxes.size()));
  for (std::size_t d = 0; d < dets.size(); ++d)
    for (std::size_t k = 0; k < g.boxes.size(); ++k) m[d][k] = IoU(dets[d], g.boxes[k]);
  return m;
}

// A RoI's mask as pixels of the image grid: its outline, or its box when it has none.
struct MaskCrop {
  PixelRect rect;
  ImageU8 pixels;  // rect-sized, 1 = inside
  long long area = 0;
};

MaskCrop MakeMaskCrop(const Roi& roi) {
  MaskCrop c;
  Roi bounds = roi;
  for (const Polygon& p : roi.outline) {
    for (const auto& v : p) {
      bounds.x0 = std::min(bounds.x0, v[0]);
      bounds.y0 = std::min(bounds.y0, v[1]);
      bounds.x1 = std::max(bounds.x1, v[0]);
      bounds.y1 = std::max(bounds.y1, v[1]);
    }
  }
  constexpr int kLimit = 1 << 20;
  c.rect = bounds.CoveredPixels(kLimit, kLimit);
  if (c.rect.empty()) return c;
  c.pixels = ImageU8(c.rect.width(), c.rect.height(), 1);
  c.pixels.Fill(0);
  const MaskGrid grid{static_cast<double>(c.rect.x0), static_cast<double>(c.rect.y0)};
  const Roi box(roi.x0, roi.y0, roi.x1, roi.y1);
  FillOutline(roi.outline.empty() ? std::vector<Polygon>{{{box.x0, box.y0},
                                                          {box.x1, box.y0},
                                                          {box.x1, box.y1},
                                                          {box.x0, box.y1}}}
                                  : roi.outline,
              grid, 1, &c.pixels);
  for (int y = 0; y < c.pixels.height(); ++y)
    for (int x = 0; x < c.pixels.width(); ++x) c.area += c.pixels(x, y);
  return c;
}

double MaskIou(const MaskCrop& a, const MaskCrop& b) {
  const int x0 = std::max(a.rect.x0, b.rect.x0), x1 = std::min(a.rect.x1, b.rect.x1);
  const int y0 = std::max(a.rect.y0, b.rect.y0), y1 = std::min(a.rect.y1, b.rect.y1);
  long long inter = 0;
  for (int y = y0; y < y1; ++y) {
    const std::uint8_t* pa = a.pixels.Row(y - a.rect.y0) + (x0 - a.rect.x0);
    const std::uint8_t* pb = b.pixels.Row(y - b.rect.y0) + (x0 - b.rect.x0);
    for (int i = 0; i < x1 - x0; ++i) inter += pa[i] & pb[i];
  }
  const long long uni = a.area + b.area - inter;
  return uni > 0 ? static_cast<double>(inter) / uni : 0.0;
}

IouMatrix MaskIous(const GroundTruthImage& g, const std::vector<Roi>& dets) {
  std::vector<MaskCrop> gt_masks, det_masks;
  for (const Roi& r : g.boxes) gt_masks.push_back(MakeMaskCrop(r));
  for (const Roi& r : dets) det_masks.push_back(MakeMaskCrop(r));
  IouMatrix m(dets.size(), std::vector<double>(g.boxes.size(), 0.0));
  for (std::size_t d = 0; d < dets.size(); ++d)
    for (std::size_t k = 0; k < g.boxes.size(); ++k)
      if (IoU(dets[d], g.boxes[k]) > 0 || !g.boxes[k].outline.empty())
        m[d][k] = MaskIou(det_masks[d], gt_masks[k]);
  return m;
}

std::vector<IouMatrix> AllIous(const std::vector<GroundTruthImage>& gt,
                               const std::vector<std::vector<Roi>>& dets, bool masks) {
  SKYSWEEP_REQUIRE(gt.size() == dets.size())
      << "evaluation: " << gt.size() << " ground-truth images but " << dets.size()
      << " detection lists";
  std::vector<IouMatrix> ious;
  for (std::size_t i = 0; i < gt.size(); ++i)
    ious.push_back(masks ? MaskIous(gt[i], dets[i]) : BoxIous(gt[i], dets[i]));
  return ious;
}

double AveragePrecisionOfIous(const std::vector<GroundTruthImage>& gt,
                              const std::vector<std::vector<Roi>>& dets,
                              const std::vector<IouMatrix>& ious, double iou_threshold,
                              bool all_point, PrecisionRecall* pr) {
  struct Det {
    float score;
    int image;
    int index;
  };
  std::vector<Det> all;
  int num_gt = 0;
  for (std::size_t i = 0; i < gt.size(); ++i) {
    SKYSWEEP_CHECK(gt[i].ignore.empty() || gt[i].ignore.size() == gt[i].boxes.size());
    for (std::size_t k = 0; k < gt[i].boxes.size(); ++k)
      if (gt[i].ignore.empty() || !gt[i].ignore[k]) ++num_gt;
    for (std::size_t k = 0; k < dets[i].size(); ++k)
      all.push_back({dets[i][k].score, static_cast<int>(i), static_cast<int>(k)});
  }
  std::stable_sort(all.begin(), all.end(),
                   [](const Det& a, const Det& b) { return a.score > b.score; });
  std::vector<std::vector<char>> used(gt.size());
  for (std::size_t i = 0; i < gt.size(); ++i) used[i].assign(gt[i].boxes.size(), 0);
  std::vector<double> recall, precision;
  std::vector<float> scores;
  int tp = 0, fp = 0;
  for (const Det& d : all) {
    const GroundTruthImage& g = gt[d.image];
    // Best unmatched non-ignored box first (pycocotools prefers real over ignored matches).
    double best_iou = iou_threshold;
    int best = -1;
    bool best_ignored = false;
    for (std::size_t k = 0; k < g.boxes.size(); ++k) {
      const bool ign = !g.ignore.empty() && g.ignore[k];
      if (!ign && used[d.image][k]) continue;
      if (best >= 0 && !best_ignored && ign) continue;
      const double iou = ious[d.image][d.index][k];
      if (iou >= best_iou || (best_ignored && !ign && iou >= iou_threshold)) {
        best_iou = iou;
        best = static_cast<int>(k);
        best_ignored = ign;
      }
    }
    if (best >= 0 && best_ignored) continue;
    if (best >= 0) {
      used[d.image][best] = 1;
      ++tp;
    } else {
      ++fp;
    }
    recall.push_back(num_gt > 0 ? static_cast<double>(tp) / num_gt : 0.0);
    precision.push_back(static_cast<double>(tp) / (tp + fp));
    scores.push_back(d.score);
  }
  if (pr) *pr = {recall, precision, scores};
  if (num_gt == 0) return 0.0;
  return all_point ? AllPointAp(recall, precision) : CocoAp(recall, precision);
}

DetectionEvalResult Evaluate(const std::vector<GroundTruthImage>& gt,
                             const std::vector<std::vector<Roi>>& dets, bool masks) {
  const std::vector<IouMatrix> ious = AllIous(gt, dets, masks);
  DetectionEvalResult r;
  r.ap50 = AveragePrecisionOfIous(gt, dets, ious, 0.5, true, &r.pr50);
  r.ap75 = AveragePrecisionOfIous(gt, dets, ious, 0.75, true, nullptr);
  double sum = 0;
  for (int t = 0; t < 10; ++t) {
    const double ap = AveragePrecisionOfIous(gt, dets, ious, 0.5 + 0.05 * t, false, nullptr);
    r.coco_ap_per_iou.push_back(ap);
    sum += ap;
  }
  r.coco_ap = sum / 10.0;
  for (const auto& g : gt)
    for (std::size_t k = 0; k < g.boxes.size(); ++k)
      if (g.ignore.empty() || !g.ignore[k]) ++r.num_ground_truth;
  for (const auto& d : dets) r.num_detections += static_cast<int>(d.size());
  return r;
}

}  // namespace

double AveragePrecision(const std::vector<GroundTruthImage>& gt,
                        const std::vector<std::vector<Roi>>& dets, double iou_threshold,
                        bool all_point, PrecisionRecall* pr) {
  return AveragePrecisionOfIous(gt, dets, AllIous(gt, dets, false), iou_threshold, all_point, pr);
}

DetectionEvalResult EvaluateDetections(const std::vector<GroundTruthImage>& gt,
                                       const std::vector<std::vector<Roi>>& dets) {
  return Evaluate(gt, dets, false);
}

DetectionEvalResult EvaluateMasks(const std::vector<GroundTruthImage>& gt,
                                  const std::vector<std::vector<Roi>>& dets) {
  return Evaluate(gt, dets, true);
}

std::string EvalResultToJson(const DetectionEvalResult& r) {
  nlohmann::json j;
  j["ap50"] = r.ap50;
  j["ap75"] = r.ap75;
  j["coco_ap"] = r.coco_ap;
  j["coco_ap_per_iou"] = r.coco_ap_per_iou;
  j["num_ground_truth"] = r.num_ground_truth;
  j["num_detections"] = r.num_detections;
  j["ap50_interpolation"] = "VOC all-point";
  j["coco_ap_interpolation"] = "COCO 101-point, IoU 0.50:0.05:0.95";
  return j.dump(2) + "\n";
}

std::string PrCurveToCsv(const PrecisionRecall& pr) {
  std::ostringstream os;
  os << "recall,precision,score\n" << std::setprecision(6);
  for (std::size_t i = 0; i < pr.recall.size(); ++i)
    os << pr.recall[i] << ',' << pr.precision[i] << ',' << pr.score[i] << '\n';
  return os.str();
}

PrecisionRecall PrCurveFromCsv(const std::string& text, const std::string& source) {
  std::istringstream in(text);
  std::string line;
  SKYSWEEP_REQUIRE(std::getline(in, line) && line.rfind("recall,precision", 0) == 0)
      << source << ": not a PR curve CSV (first line must be \"recall,precision,score\")";
  PrecisionRecall pr;
  for (int row = 2; std::getline(in, line); ++row) {
    if (line.empty()) continue;
    std::istringstream ls(line);
    double recall = 0, precision = 0, score = 0;
    char c1 = 0, c2 = 0;
    ls >> recall >> c1 >> precision >> c2 >> score;
    SKYSWEEP_REQUIRE(ls && c1 == ',' && c2 == ',' && (ls >> std::ws).eof())
        << source << ":" << row << ": expected \"recall,precision,score\", got \"" << line << "\"";
    SKYSWEEP_REQUIRE(std::isfinite(recall) && std::isfinite(precision) && std::isfinite(score) &&
                     recall >= 0 && recall <= 1 && precision >= 0 && precision <= 1)
        << source << ":" << row << ": recall and precision must be finite and in [0, 1]";
    SKYSWEEP_REQUIRE(pr.recall.empty() || recall >= pr.recall.back())
        << source << ":" << row << ": recall decreases (rows must be in descending score order)";
    pr.recall.push_back(recall);
    pr.precision.push_back(precision);
    pr.score.push_back(static_cast<float>(score));
  }
  return pr;
}

DetectionEvalResult EvaluateDetectionsInSizeRange(const std::vector<GroundTruthImage>& gt,
                                                  const std::vector<std::vector<Roi>>& dets,
                                                  const std::vector<double>& scales, double lo,
                                                  double hi) {
  auto inside = [&](const Roi& r, double s) {
    const double side = s * std::max(r.width(), r.height());
    return side >= lo && side < hi;
  };
  std::vector<GroundTruthImage> g = gt;
  std::vector<std::vector<Roi>> d(dets.size());
  for (std::size_t i = 0; i < gt.size(); ++i) {
    g[i].ignore.resize(g[i].boxes.size(), false);
    for (std::size_t k = 0; k < g[i].boxes.size(); ++k)
      g[i].ignore[k] = g[i].ignore[k] || !inside(g[i].boxes[k], scales[i]);
    for (const Roi& r : dets[i]) {
      bool keep = inside(r, scales[i]);
      for (std::size_t k = 0; k < g[i].boxes.size() && !keep; ++k)
        keep = !g[i].ignore[k] && IoU(r, g[i].boxes[k]) >= 0.5;
      if (keep) d[i].push_back(r);
    }
  }
  return EvaluateDetections(g, d);
}

}  // namespace skysweep::detect
