// SGM domains of the selective plane sweep (Ruf et al. 2018, Sec. 3.2): the RoI boxes at
// processing scale, each grown by a margin into the rectangle SGM runs on, and the per-pixel
// fusion of the domains' winners into the output maps.
// Deviation: overlapping domains are merged into their bounding rectangle when it adds little
// area (the paper runs every box alone); overlapping boxes keep the higher confidence per pixel.
#pragma once

#include <vector>

#include "skysweep/core/image.h"
#include "skysweep/core/roi.h"

namespace skysweep::depth {

// Overlapping domains are merged when their bounding rectangle is at most this many times the
// area they cover together. Merging removes the duplicated matching and SGM work of overlapping
// boxes (clusters of detections on a town are common) and gives the paths of the merged boxes the
// context of their neighbours; boxes that merely touch diagonally stay apart.
constexpr double kDomainMergeSlack = 1.3;

// One SGM domain, in pixels of the processing-scale reference image.
struct SgmDomain {
  PixelRect rect;                // where cost, SGM and WTA run
  std::vector<PixelRect> boxes;  // the pixels this domain writes (inside rect)
  std::vector<int> rois;         // index into the input RoIs of each box (-1: the full image)
};

// The domains of `rois` (input-image pixels of an input_width x input_height image) at the
// processing size width x height: each box scaled, CoveredPixels, grown by `margin` pixels and
// clipped to the image, then merged (MergeOverlappingDomains). Boxes that cover no pixel are
// dropped. `rois` empty = one domain, the full image.
std::vector<SgmDomain> PlanDomains(const std::vector<Roi>& rois, int input_width, int input_height,
                                   int width, int height, int margin);

// Repeatedly merges the first pair (i < j, in order) of overlapping domains whose bounding
// rectangle is <= kDomainMergeSlack x their union: domain i becomes the bounding rectangle with
// the boxes of i then j, domain j is removed; until no pair qualifies.
void MergeOverlappingDomains(std::vector<SgmDomain>* domains);

// The same merge rule for plain rectangles (the Census footprints of the domains in one view):
// overlapping rects are replaced by their bounding rect while it is <= kDomainMergeSlack x their
// union, so little is computed twice and little outside the footprints.
void MergeOverlappingRects(std::vector<PixelRect>* rects);

// Per-pixel maps of one domain (rect-sized) or of the whole output (full size).
struct DepthMaps {
  ImageView<float> plane_index;
  ImageView<float> confidence;
  ImageView<float> depth;
};

// Writes the winners of one domain into the output maps: for each pixel of the domain's boxes,
// where the domain's confidence is higher than `out.confidence` holds (-1 = no domain yet), sets
// confidence, plane_index and depth. Ties keep the earlier domain. `domain` maps are
// rect.width() x rect.height(), `out` full size.
void FuseDomain(const SgmDomain& domain, const DepthMaps& domain_maps, const DepthMaps& out);

}  // namespace skysweep::depth
