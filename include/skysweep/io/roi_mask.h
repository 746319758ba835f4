// Object masks carried as RoI outlines (roi.h): rasterised into label images and traced back from
// binary masks (OpenCV). Every grid here maps its pixel (i, j) to the continuous image rectangle
// [x0 + i sx, x0 + (i + 1) sx) x [y0 + j sy, y0 + (j + 1) sy); a pixel belongs to a polygon when
// its centre lies inside it.
#pragma once

#include <cstdint>
#include <vector>

#include "skysweep/core/image.h"
#include "skysweep/core/roi.h"

namespace skysweep {

// Where a mask grid lies in image coordinates (see above). The default is the image's own grid.
struct MaskGrid {
  double x0 = 0, y0 = 0, sx = 1, sy = 1;
};

// Sets to `value` every pixel of `mask` whose centre lies inside one of the polygons (even-odd
// over each polygon; the polygons of one outline are filled one after the other).
void FillOutline(const std::vector<Polygon>& outline, const MaskGrid& grid, std::uint8_t value,
                 ImageU8* mask);

// Label image of width x height (image grid): pixel = k + 1 for the first RoI k (list order: the
// highest score first) whose outline holds it, 0 = none. RoIs without an outline add nothing.
// At most 65535 RoIs.
ImageU16 RasterizeOutlines(const std::vector<Roi>& rois, int width, int height);

// 1 where a depth map filtered by the outlines keeps its value, else 0: pixels inside an outline,
// inside a box that has no outline, or outside every box that has one.
ImageU8 OutlineKeepMask(const std::vector<Roi>& rois, int width, int height);

// The outline of a binary mask (non-zero = inside) on `grid`: one polygon per 8-connected
// component of at least `min_pixels` pixels, holes filled. Vertices lie a quarter of a mask pixel
// inside the component's pixel edges (traced at twice the resolution), so FillOutline on the same
// grid gives the component back; `tolerance` > 0 simplifies them (Douglas-Peucker, in mask pixels).
std::vector<Polygon> TraceOutline(ImageView<const std::uint8_t> mask, const MaskGrid& grid,
                                  double tolerance, int min_pixels = 1);

}  // namespace skysweep
