// Soft-NMS (Bodla et al., ICCV 2017, Algorithm 1) and greedy hard NMS. See soft_nms.h.
// Deviation: none in the decay rules; ties in score are broken by the lower input index so the
// result is deterministic.
#include "skysweep/detect/soft_nms.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <sstream>

#include "skysweep/core/error.h"

namespace skysweep::detect {

std::string_view ToString(NmsMethod method) {
  switch (method) {
    case NmsMethod::kLinear:
      return "linear";
    case NmsMethod::kGaussian:
      return "gaussian";
    case NmsMethod::kHard:
      return "hard";
  }
  return "?";
}

NmsMethod NmsMethodFromString(std::string_view name) {
  if (name == "linear") return NmsMethod::kLinear;
  if (name == "gaussian") return NmsMethod::kGaussian;
  if (name == "hard") return NmsMethod::kHard;
  SKYSWEEP_FAIL() << "unknown NMS method '" << name << "' (expected linear, gaussian or hard)";
}

FieldError SoftNmsOptions::Validate() const {
  if (!(iou_threshold > 0 && iou_threshold <= 1)) {
    return InvalidField("iou_threshold") << "= " << iou_threshold << " must be in (0, 1]";
  }
  if (!(sigma > 0)) return InvalidField("sigma") << "= " << sigma << " must be > 0";
  if (!(score_threshold >= 0 && score_threshold < 1)) {
    return InvalidField("score_threshold") << "= " << score_threshold << " must be in [0, 1)";
  }
  if (max_detections < 0) {
    return InvalidField("max_detections") << "= " << max_detections << " must be >= 0";
  }
  return {};
}

std::vector<int> SoftNmsIndices(const std::vector<Roi>& rois, const SoftNmsOptions& options,
                                std::vector<float>* scores_out) {
  ThrowIfInvalid(options.Validate().Prefixed("nms"));
  const int n = static_cast<int>(rois.size());
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::vector<float> score(n);
  for (int i = 0; i < n; ++i) score[i] = rois[i].score;
  std::vector<int> keep;
  if (scores_out) scores_out->clear();
  // `order[k..n)` is the candidate set D of the paper; each round moves its best box to `keep`.
  for (int k = 0; k < n; ++k) {
    int best = k;
    for (int m = k + 1; m < n; ++m) {
      const int a = order[m], b = order[best];
      if (score[a] > score[b] || (score[a] == score[b] && a < b)) best = m;
    }
    std::swap(order[k], order[best]);
    const int i = order[k];
    if (score[i] < options.score_threshold) break;  // everything left is lower
    keep.push_back(i);
    if (scores_out) scores_out->push_back(score[i]);
    if (options.max_detections > 0 && static_cast<int>(keep.size()) >= options.max_detections)
      break;
    for (int m = k + 1; m < n; ++m) {
      const int j = order[m];
      const double iou = IoU(rois[i], rois[j]);
      double w = 1.0;
      switch (options.method) {
        case NmsMethod::kLinear:
          w = iou >= options.iou_threshold ? 1.0 - iou : 1.0;
          break;
        case NmsMethod::kGaussian:
          w = std::exp(-iou * iou / options.sigma);
          break;
        case NmsMethod::kHard:
          w = iou >= options.iou_threshold ? 0.0 : 1.0;
          break;
      }
      score[j] = static_cast<float>(score[j] * w);
    }
  }
  return keep;
}

std::vector<Roi> SoftNms(const std::vector<Roi>& rois, const SoftNmsOptions& options) {
  std::vector<float> scores;
  const std::vector<int> keep = SoftNmsIndices(rois, options, &scores);
  std::vector<Roi> out;
  out.reserve(keep.size());
  for (std::size_t k = 0; k < keep.size(); ++k) {
    out.push_back(rois[keep[k]]);
    out.back().score = scores[k];
  }
  return out;
}

std::vector<int> HardNmsSorted(const float* boxes, int n, float iou_threshold, int max_keep) {
  std::vector<float> area(n);
  for (int i = 0; i < n; ++i) {
    const float* b = boxes + 4 * i;
    area[i] = std::max(0.0f, b[2] - b[0]) * std::max(0.0f, b[3] - b[1]);
  }
  std::vector<char> suppressed(n, 0);
  std::vector<int> keep;
  for (int i = 0; i < n; ++i) {
    if (suppressed[i]) continue;
    keep.push_back(i);
    if (max_keep > 0 && static_cast<int>(keep.size()) >= max_keep) break;
    const float* a = boxes + 4 * i;
    for (int j = i + 1; j < n; ++j) {
      if (suppressed[j]) continue;
      const float* b = boxes + 4 * j;
      const float iw = std::min(a[2], b[2]) - std::max(a[0], b[0]);
      if (iw <= 0) continue;
      const float ih = std::min(a[3], b[3]) - std::max(a[1], b[1]);
      if (ih <= 0) continue;
      const float inter = iw * ih;
      const float uni = area[i] + area[j] - inter;
      if (uni > 0 && inter >= iou_threshold * uni) suppressed[j] = 1;
    }
  }
  return keep;
}

}  // namespace skysweep::detect
