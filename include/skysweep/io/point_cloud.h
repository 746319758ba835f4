// Binary little-endian PLY point clouds (x y z float + red green blue uchar).
#pragma once

#include <string>

#include "skysweep/core/camera.h"
#include "skysweep/core/image.h"

namespace skysweep {

// One point per valid depth pixel (depth > 0, finite), back-projected with `camera` (which must
// match the depth map's size) and coloured from `image` (RGB or gray; resized to the depth map's
// size when it differs). Returns the number of points written.
long long WriteDepthPly(const std::string& path, ImageView<const float> depth, const Camera& camera,
                        ImageView<const std::uint8_t> image);

}  // namespace skysweep
