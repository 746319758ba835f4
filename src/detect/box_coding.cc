// Faster R-CNN anchors and box deltas (Ren et al. 2015); reference implementation and test oracle
// for the tensor versions in rpn.cc. Deviation: no "+1" in widths (continuous pixel edges).
#include "skysweep/detect/box_coding.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "skysweep/core/error.h"

namespace skysweep::detect {

FieldError AnchorOptions::Validate() const {
  if (stride <= 0) return InvalidField("stride") << "= " << stride << " must be > 0";
  if (scales.empty()) return {"scales", "must not be empty"};
  if (ratios.empty()) return {"ratios", "must not be empty"};
  for (float s : scales) {
    if (!(s > 0)) return InvalidField("scales") << "must be > 0, has " << s;
  }
  for (float r : ratios) {
    if (!(r > 0)) return InvalidField("ratios") << "must be > 0, has " << r;
  }
  return {};
}

std::vector<Box> GenerateAnchors(const AnchorOptions& options, int feat_w, int feat_h) {
  ThrowIfInvalid(options.Validate().Prefixed("anchors"));
  std::vector<Box> cell;
  for (float r : options.ratios) {
    for (float s : options.scales) {
      const float side = s * options.stride;
      const float w = side / std::sqrt(r), h = side * std::sqrt(r);
      cell.push_back({-0.5f * w, -0.5f * h, 0.5f * w, 0.5f * h});
    }
  }
  std::vector<Box> out;
  out.reserve(static_cast<std::size_t>(feat_w) * feat_h * cell.size());
  for (int y = 0; y < feat_h; ++y) {
    for (int x = 0; x < feat_w; ++x) {
      const float cx = (x + 0.5f) * options.stride, cy = (y + 0.5f) * options.stride;
      for (const Box& c : cell) out.push_back({cx + c[0], cy + c[1], cx + c[2], cy + c[3]});
    }
  }
  return out;
}

Delta EncodeBox(const Box& box, const Box& anchor, const std::array<float, 4>& wt) {
  const float aw = anchor[2] - anchor[0], ah = anchor[3] - anchor[1];
  const float acx = anchor[0] + 0.5f * aw, acy = anchor[1] + 0.5f * ah;
  const float bw = box[2] - box[0], bh = box[3] - box[1];
  const float bcx = box[0] + 0.5f * bw, bcy = box[1] + 0.5f * bh;
  return {wt[0] * (bcx - acx) / aw, wt[1] * (bcy - acy) / ah, wt[2] * std::log(bw / aw),
          wt[3] * std::log(bh / ah)};
}

Box DecodeBox(const Delta& d, const Box& anchor, const std::array<float, 4>& wt) {
  static const float kClamp = std::log(1000.0f / 16.0f);
  const float aw = anchor[2] - anchor[0], ah = anchor[3] - anchor[1];
  const float acx = anchor[0] + 0.5f * aw, acy = anchor[1] + 0.5f * ah;
  const float cx = acx + d[0] / wt[0] * aw, cy = acy + d[1] / wt[1] * ah;
  const float w = aw * std::exp(std::min(d[2] / wt[2], kClamp));
  const float h = ah * std::exp(std::min(d[3] / wt[3], kClamp));
  return {cx - 0.5f * w, cy - 0.5f * h, cx + 0.5f * w, cy + 0.5f * h};
}

float BoxIoU(const Box& a, const Box& b) {
  const float iw = std::min(a[2], b[2]) - std::max(a[0], b[0]);
  const float ih = std::min(a[3], b[3]) - std::max(a[1], b[1]);
  if (iw <= 0 || ih <= 0) return 0.0f;
  const float inter = iw * ih;
  const float uni = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter;
  return uni > 0 ? inter / uni : 0.0f;
}

}  // namespace skysweep::detect
