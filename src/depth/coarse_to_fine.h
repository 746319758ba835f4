// Coarse-to-fine plane sweep (DepthOptions::coarse_to_fine): the pieces that tie the coarse pass
// (half resolution, half the planes of each set, the exact sweep) to the band-limited full-
// resolution pass (stages.h: CostInput::band_offset, SgmBand, WtaBand).
//
// A full-resolution pixel takes a band of consecutive planes around the depth its coarse cell
// found, as narrow as the coarse pass allows: it spans the coarse winners of the 3x3 cells around
// it (so the fine pass can still choose any of them near an edge) plus a margin, at least
// min_planes and at most max_planes wide; where the coarse winner is ambiguous (coarse confidence
// below ambiguous_confidence) at least ambiguous_planes wide. Where even max_planes cannot span the
// 3x3 winners (a large depth discontinuity) it is centred on the cell's own winner. Planes outside
// a pixel's band are never matched nor aggregated.
#pragma once

#include <cstdint>
#include <vector>

#include "skysweep/core/image.h"
#include "skysweep/core/roi.h"
#include "skysweep/depth/depth_engine.h"
#include "skysweep/depth/depth_options.h"
#include "stages.h"

namespace skysweep::depth {

// The plane sets of the coarse pass: each set with half its planes (at least 2), same normals.
std::vector<PlaneSet> CoarsePlaneSets(const std::vector<PlaneSet>& fine);

// The plane sets that sweep `range` at the step of a sweep of `sets` over `image` (DepthOptions::
// roi_fine_step off): the span [i0, i1] of set 0's image planes (uniform in inverse depth) that
// holds `range`, grown symmetrically to at least min(min_planes, set 0's planes) planes and to a
// multiple of `multiple` (16 keeps the coarse-to-fine bands, and so the SIMD kernels, in whole
// vectors); the other sets scaled to the same span (and rounded up to the multiple). *snapped
// becomes the span's depth range, so the returned sets over *snapped are exactly set 0's image
// planes i0..i1. A span beyond the image's planes is allowed (an own range reaching past the image
// range) while its far end stays in front of the camera; when it would need at least as many planes
// as `sets` have, `sets` and `range` are returned unchanged.
std::vector<PlaneSet> PlaneSetsAtImageStep(const std::vector<PlaneSet>& sets,
                                           const DepthRange& image, const DepthRange& range,
                                           int min_planes, int multiple, DepthRange* snapped);

// Size of the coarse image of a width x height image: half, rounded up.
inline int CoarseSize(int size) { return (size + 1) / 2; }

// The coarse pixels covering the full-resolution `rect` (clipped to coarse_width x coarse_height).
PixelRect CoarseRect(const PixelRect& rect, int coarse_width, int coarse_height);

// The full-resolution pixels of `coarse_rect` (clipped to width x height).
PixelRect FineRect(const PixelRect& coarse_rect, int width, int height);

// One coarse pass of a key-frame: a coarse rect (coarse-image pixels) and the SGM domains whose
// plane bands come from its winners (indices into the domain list, ascending).
struct CoarseDomain {
  PixelRect rect;
  std::vector<int> domains;
};

// The coarse passes of SGM domains (full-resolution rects of a width x height image): each
// domain's CoarseRect grown around its centre to at least min_size coarse pixels a side (clipped to
// the coarse image), so SGM's paths reach its pixels with context. Two overlapping passes merge
// into their bounding rect when it is no larger than the two together (the merged pass matches no
// more pixels, and its overlap once), and all of them become one pass over the whole coarse image
// when they would match at least as many pixels.
std::vector<CoarseDomain> PlanCoarseDomains(const std::vector<PixelRect>& domain_rects, int width,
                                            int height, int min_size);

// 2x2 maximum of a rect-sized mask (full resolution, `rect`) onto the coarse rect's pixels: a
// coarse pixel is on a line when any of its full-resolution pixels inside `rect` is (the mask's
// rect may be larger than the coarse rect's pixels: the part outside is not read).
void CoarseLineMask(const std::vector<std::uint8_t>& mask, const PixelRect& rect,
                    const PixelRect& coarse_rect, std::vector<std::uint8_t>* out);

// Maps a coarse plane index (continuous, index space of CoarsePlaneSets(fine)) to the fine index
// space of the same depth along the same set (inverse depth is linear in the index in both),
// clamped to the set's fine planes. The coarse planes may sweep a wider range than the fine ones
// (a coarse pass shared by several SGM domains sweeps the union of their ranges).
class CoarseToFineIndex {
 public:
  // Both over the same depth range.
  explicit CoarseToFineIndex(const std::vector<PlaneSet>& fine);
  // The coarse planes (CoarsePlaneSets(fine)) over `coarse_range`, the fine ones over
  // `fine_range`.
  CoarseToFineIndex(const std::vector<PlaneSet>& fine, const DepthRange& coarse_range,
                    const DepthRange& fine_range);
  // Coarse sets over `coarse_range` (any plane counts; the same sets and normals in the same
  // order as `fine`), fine sets over `fine_range`.
  CoarseToFineIndex(const std::vector<PlaneSet>& coarse, const DepthRange& coarse_range,
                    const std::vector<PlaneSet>& fine, const DepthRange& fine_range);
  float operator()(float coarse_index) const;

 private:
  std::vector<int> coarse_start_, fine_start_, coarse_count_, fine_count_;
  // fine local index = scale_[s] * coarse local index + offset_[s]
  std::vector<float> scale_, offset_;
};

struct BandLimits {
  int min_planes = 16;  // multiples of 16 keep the SIMD kernels
  int max_planes = 64;
  int ambiguous_planes = 48;          // at least this wide where the coarse winner is ambiguous
  int margin = 2;                     // planes beyond the 3x3 winners on either side
  float ambiguous_confidence = 0.1f;  // coarse confidence below which a winner is ambiguous
};

// The bands of the full-resolution pixels of `rect` (row-major, rect-sized, packed) among the
// `num_planes` fine planes, from the coarse winners and confidences (coarse index space,
// covering `coarse_rect`), by the rule at the top of this file.
void MakePlaneBands(ImageView<const float> coarse_index, ImageView<const float> coarse_confidence,
                    const PixelRect& coarse_rect, const PixelRect& rect,
                    const CoarseToFineIndex& to_fine, const BandLimits& limits, int num_planes,
                    PlaneBands* bands);

}  // namespace skysweep::depth
