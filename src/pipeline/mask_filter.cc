#include "mask_filter.h"

#include "roi_source.h"
#include "skysweep/io/roi_mask.h"

namespace skysweep::pipeline {

bool AnyOutline(const std::vector<Roi>& rois) {
  for (const Roi& r : rois)
    if (!r.outline.empty()) return true;
  return false;
}

long long FilterDepthByOutlines(const std::vector<Roi>& rois, int from_width, int from_height,
                                depth::DepthResult* result) {
  ImageF32& depth = result->depth;
  if (!AnyOutline(rois) || depth.empty()) return 0;
  const std::vector<Roi> at_depth =
      RoisResized(rois, from_width, from_height, depth.width(), depth.height());
  const ImageU8 keep = OutlineKeepMask(at_depth, depth.width(), depth.height());
  const bool has_confidence =
      result->confidence.width() == depth.width() && result->confidence.height() == depth.height();
  long long removed = 0;
  for (int y = 0; y < depth.height(); ++y) {
    const std::uint8_t* k = keep.Row(y);
    float* d = depth.Row(y);
    for (int x = 0; x < depth.width(); ++x) {
      if (k[x]) continue;
      removed += d[x] > 0;
      d[x] = 0;
      if (has_confidence) result->confidence(x, y) = 0;
    }
  }
  return removed;
}

}  // namespace skysweep::pipeline
