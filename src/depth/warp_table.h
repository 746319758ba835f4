// The plane-induced homographies of the sweep (Ruf et al. 2018, Sec. 3.2; Collins 1996): one
// 3x3 homography per matching view and plane, mapping reference pixels to the view's pixels,
// stored as the SoA table the cost kernels read (stages.h WarpTable).
#pragma once

#include <array>
#include <cstdint>
#include <vector>

#include "skysweep/core/camera.h"
#include "skysweep/depth/depth_engine.h"
#include "stages.h"

namespace skysweep::depth {

// Fills `table` for the reference camera `ref` and the matching cameras `views` (all at
// processing scale): h[v][k][p] = PlaneInducedHomography(ref, views[v], plane p)(k / 3, k % 3)
// as float, for p < planes.size(), padded to a multiple of 16 with copies of the last plane.
// Reuses the table's storage.
void BuildWarpTable(const Camera& ref, const std::array<Camera, 4>& views,
                    const std::vector<SweepPlane>& planes, WarpTable* table);

// The pixels of matching view `view` whose Census the cost stage can read for the reference
// pixels of `rect` over all planes of `table`: each plane maps the rect (w' > 0 at its corners,
// hence everywhere in it) to a convex quadrilateral, so the bounding box of the four corner pixel
// centres mapped by every plane, grown by one pixel for the float arithmetic of the kernels and
// clipped to the view, holds every valid sample. The whole view when a corner maps behind the
// view's camera (w' <= 0) for some plane; empty when no sample can fall into the view.
PixelRect SampleFootprint(const WarpTable& table, int view, const PixelRect& rect);
// The same over the planes [first_plane, end_plane) only (a band-limited sweep's planes).
PixelRect SampleFootprint(const WarpTable& table, int view, const PixelRect& rect, int first_plane,
                          int end_plane);

// refinable[d] != 0 when plane d and its two neighbours in the cost volume belong to the same
// plane set, so a parabola through their costs is meaningful (WTA sub-plane refinement).
std::vector<std::uint8_t> RefinablePlanes(const std::vector<SweepPlane>& planes);

}  // namespace skysweep::depth
