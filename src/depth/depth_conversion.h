// Depth from the winning plane (Ruf et al. 2018, Sec. 3.2): the z-depth at which the ray of each
// pixel meets its winning plane. Deviation: for a fractional (refined) plane index the inverse
// plane distance is interpolated linearly between the two neighbouring planes (the sweep samples
// planes uniformly in inverse distance), keeping the normal of the lower one.
#pragma once

#include <vector>

#include "skysweep/core/camera.h"
#include "skysweep/core/image.h"
#include "skysweep/core/roi.h"
#include "skysweep/depth/depth_engine.h"

namespace skysweep::depth {

// For each pixel of the processing-scale maps (all reference.width() x reference.height()):
//  * confidence < 0 (no domain covers the pixel): confidence becomes 0, depth 0;
//  * else depth = RayPlaneDepthFromInverseDistance at the pixel centre for the plane at
//    plane_index (interpolated as above; indices >= planes.size() - 1 take the last plane) when
//    confidence >= min_confidence and plane_index >= 0 and the result is finite and > 0; else 0.
// Returns the number of covered pixels (confidence >= 0 on entry).
long long PlaneIndexToDepth(const Camera& reference, const std::vector<SweepPlane>& planes,
                            double min_confidence, ImageView<const float> plane_index,
                            ImageView<float> confidence, ImageView<float> depth);

// The same conversion for the rect-sized maps of one SGM domain (pixel (x, y) of the maps is
// pixel (rect.x0 + x, rect.y0 + y) of `reference`), with that domain's own planes; every pixel is
// covered (confidence >= 0). Rows in parallel on num_threads (the same result).
void DomainPlaneIndexToDepth(const Camera& reference, const std::vector<SweepPlane>& planes,
                             double min_confidence, const PixelRect& rect,
                             ImageView<const float> plane_index, ImageView<const float> confidence,
                             ImageView<float> depth, int num_threads = 1);

}  // namespace skysweep::depth
