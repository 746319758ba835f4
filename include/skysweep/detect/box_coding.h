// Anchors and box regression targets of Faster R-CNN (Ren et al., NIPS 2015, Sec. 3.1.2).
//
// Boxes are [x0, y0, x1, y1] in continuous pixel coordinates (roi.h: x1 exclusive), so width =
// x1 - x0 (no "+1" as in the original Caffe code; this is the one deviation). An anchor of
// scale s and aspect ratio r (= height / width) centred on feature cell (i, j) of a stride-S map
// has centre ((i + 0.5) S, (j + 0.5) S), area (s S)^2, width s S / sqrt(r), height s S sqrt(r).
// Deltas: dx = (cx - cx_a) / w_a, dy = (cy - cy_a) / h_a, dw = log(w / w_a), dh = log(h / h_a),
// each multiplied by a weight (1, 1, 1, 1 for the RPN; 10, 10, 5, 5 for the RoI head).
#pragma once

#include <array>
#include <string>
#include <vector>

#include "skysweep/core/error.h"

namespace skysweep::detect {

using Box = std::array<float, 4>;    // x0, y0, x1, y1
using Delta = std::array<float, 4>;  // dx, dy, dw, dh

struct AnchorOptions {
  // Feature stride S in input pixels (16 for VGG-16 conv5_3 and ResNet-18 C4).
  int stride = 16;
  // Anchor side lengths in units of the stride: the defaults give 32..512 px squares. Paper:
  // {8, 16, 32} (128..512 px); we add 2 and 4 because aerial buildings are small. > 0 each.
  std::vector<float> scales = {2, 4, 8, 16, 32};
  // Aspect ratios height / width. Paper: {0.5, 1, 2}. > 0 each.
  std::vector<float> ratios = {0.5f, 1.0f, 2.0f};

  int NumAnchorsPerCell() const { return static_cast<int>(scales.size() * ratios.size()); }
  FieldError Validate() const;
};

// The A = |scales| x |ratios| anchors of every cell, ordered (row y, column x, ratio, scale):
// index ((y * feat_w + x) * A + a), a = ratio_index * |scales| + scale_index.
std::vector<Box> GenerateAnchors(const AnchorOptions& options, int feat_w, int feat_h);

// Box -> deltas relative to `anchor` and back; weights (wx, wy, ww, wh).
Delta EncodeBox(const Box& box, const Box& anchor, const std::array<float, 4>& weights);
// dw, dh are clamped to log(1000 / 16) as in torchvision so exp() cannot overflow.
Box DecodeBox(const Delta& delta, const Box& anchor, const std::array<float, 4>& weights);

float BoxIoU(const Box& a, const Box& b);

}  // namespace skysweep::detect
