// Non-maximum suppression of scored boxes: Soft-NMS (Bodla et al., "Soft-NMS - Improving Object
// Detection With One Line of Code", ICCV 2017) with linear or Gaussian score decay, and classic
// hard NMS. Follows Algorithm 1 of the paper; boxes whose decayed score falls below
// `score_threshold` are dropped (the paper's reference code does the same with 0.001).
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "skysweep/core/error.h"
#include "skysweep/core/roi.h"

namespace skysweep::detect {

enum class NmsMethod {
  kLinear,    // s_i *= (1 - IoU) when IoU >= Nt (the paper's default, Nt = 0.3)
  kGaussian,  // s_i *= exp(-IoU^2 / sigma) for every remaining box
  kHard,      // s_i = 0 when IoU >= Nt (classic greedy NMS)
};
std::string_view ToString(NmsMethod method);
NmsMethod NmsMethodFromString(std::string_view name);  // "linear" | "gaussian" | "hard"

struct SoftNmsOptions {
  NmsMethod method = NmsMethod::kLinear;
  // Nt: IoU at or above which the linear / hard rules decay a box. Range (0, 1].
  double iou_threshold = 0.3;
  // Gaussian decay width sigma (in IoU^2 units). Range > 0. Used by kGaussian only.
  double sigma = 0.5;
  // Boxes whose (decayed) score drops below this are removed. Range [0, 1).
  double score_threshold = 0.001;
  // At most this many boxes are returned (highest scores first). 0 = no limit.
  int max_detections = 0;

  // Empty when valid, else the first field at fault.
  FieldError Validate() const;
};

// Returns the kept indices into `rois`, in selection order, and writes the decayed scores into
// `scores_out` (same order as the result; may be nullptr). Input scores are Roi::score.
std::vector<int> SoftNmsIndices(const std::vector<Roi>& rois, const SoftNmsOptions& options,
                                std::vector<float>* scores_out = nullptr);
// Convenience: the kept boxes with their decayed scores, highest first.
std::vector<Roi> SoftNms(const std::vector<Roi>& rois, const SoftNmsOptions& options);

// Classic greedy NMS on raw float boxes laid out [x0, y0, x1, y1] x n, already sorted by score
// descending (the RPN's proposal filter; O(n^2) worst case). Returns kept indices, at most
// `max_keep` (0 = all).
std::vector<int> HardNmsSorted(const float* boxes, int n, float iou_threshold, int max_keep);

}  // namespace skysweep::detect
