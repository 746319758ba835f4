// Building masks applied to a depth map: inside each box that carries an outline (Roi::outline,
// from a detector with a mask head or an RoI file), only the outline's pixels keep their depth.
#pragma once

#include <vector>

#include "skysweep/core/roi.h"
#include "skysweep/depth/depth_engine.h"

namespace skysweep::pipeline {

bool AnyOutline(const std::vector<Roi>& rois);

// Sets depth (and confidence) to 0 on the pixels of `result` that lie inside a box with an outline
// but outside every outline and every box without one (io/roi_mask.h OutlineKeepMask). `rois` are
// in the pixels of a from_width x from_height image of the same view. Returns the pixels that lost
// their depth (> 0 before).
long long FilterDepthByOutlines(const std::vector<Roi>& rois, int from_width, int from_height,
                                depth::DepthResult* result);

}  // namespace skysweep::pipeline
