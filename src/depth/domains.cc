// SGM domains: planning, merging and fusion (domains.h).
#include "domains.h"

#include <algorithm>

namespace skysweep::depth {
namespace {

PixelRect Bounding(const PixelRect& a, const PixelRect& b) {
  return {std::min(a.x0, b.x0), std::min(a.y0, b.y0), std::max(a.x1, b.x1), std::max(a.y1, b.y1)};
}
PixelRect Overlap(const PixelRect& a, const PixelRect& b) {
  return {std::max(a.x0, b.x0), std::max(a.y0, b.y0), std::min(a.x1, b.x1), std::min(a.y1, b.y1)};
}

}  // namespace

std::vector<SgmDomain> PlanDomains(const std::vector<Roi>& rois, int input_width, int input_height,
                                   int width, int height, int margin) {
  std::vector<SgmDomain> domains;
  if (rois.empty()) {
    const PixelRect full{0, 0, width, height};
    domains.push_back(SgmDomain{full, {full}, {-1}});
    return domains;
  }
  const double sx = static_cast<double>(width) / input_width;
  const double sy = static_cast<double>(height) / input_height;
  for (std::size_t i = 0; i < rois.size(); ++i) {
    Roi s = rois[i];
    s.x0 *= sx;
    s.x1 *= sx;
    s.y0 *= sy;
    s.y1 *= sy;
    const PixelRect box = s.CoveredPixels(width, height);
    if (box.empty()) continue;
    const PixelRect rect{std::max(0, box.x0 - margin), std::max(0, box.y0 - margin),
                         std::min(width, box.x1 + margin), std::min(height, box.y1 + margin)};
    domains.push_back(SgmDomain{rect, {box}, {static_cast<int>(i)}});
  }
  MergeOverlappingDomains(&domains);
  return domains;
}

void MergeOverlappingDomains(std::vector<SgmDomain>* domains) {
  bool merged = true;
  while (merged) {
    merged = false;
    for (std::size_t i = 0; i < domains->size() && !merged; ++i) {
      for (std::size_t j = i + 1; j < domains->size() && !merged; ++j) {
        const PixelRect& a = (*domains)[i].rect;
        const PixelRect& b = (*domains)[j].rect;
        const PixelRect inter = Overlap(a, b);
        if (inter.empty()) continue;
        const PixelRect bound = Bounding(a, b);
        const long long covered = a.area() + b.area() - inter.area();
        if (bound.area() > kDomainMergeSlack * covered) continue;
        SgmDomain& into = (*domains)[i];
        into.rect = bound;
        const std::vector<PixelRect>& from = (*domains)[j].boxes;
        into.boxes.insert(into.boxes.end(), from.begin(), from.end());
        const std::vector<int>& from_rois = (*domains)[j].rois;
        into.rois.insert(into.rois.end(), from_rois.begin(), from_rois.end());
        domains->erase(domains->begin() + j);
        merged = true;
      }
    }
  }
}

void MergeOverlappingRects(std::vector<PixelRect>* rects) {
  std::vector<SgmDomain> domains;
  for (const PixelRect& r : *rects) {
    if (!r.empty()) domains.push_back(SgmDomain{r, {}, {}});
  }
  MergeOverlappingDomains(&domains);
  rects->clear();
  for (const SgmDomain& d : domains) rects->push_back(d.rect);
}

void FuseDomain(const SgmDomain& domain, const DepthMaps& domain_maps, const DepthMaps& out) {
  const PixelRect& rect = domain.rect;
  for (const PixelRect& box : domain.boxes) {
    for (int y = box.y0; y < box.y1; ++y) {
      for (int x = box.x0; x < box.x1; ++x) {
        const int dx = x - rect.x0, dy = y - rect.y0;
        float& fc = out.confidence(x, y);
        const float c = domain_maps.confidence(dx, dy);
        if (c > fc) {
          fc = c;
          out.plane_index(x, y) = domain_maps.plane_index(dx, dy);
          out.depth(x, y) = domain_maps.depth(dx, dy);
        }
      }
    }
  }
}

}  // namespace skysweep::depth
