// Ray-plane depth of the winning planes (depth_conversion.h).
#include "depth_conversion.h"

#include <cmath>

#include "skysweep/core/error.h"
#include "skysweep/core/parallel.h"

namespace skysweep::depth {
namespace {

// z-depth of pixel (x, y) of `reference` on the plane at fractional `index`; 0 when invalid.
float DepthAt(const Camera& reference, const std::vector<SweepPlane>& planes,
              const std::vector<double>& inv_distance, int x, int y, float index) {
  const int num_planes = static_cast<int>(planes.size());
  int k = static_cast<int>(std::floor(index));
  double f = index - k;
  if (k >= num_planes - 1) {
    k = num_planes - 1;
    f = 0;
  }
  const double invd =
      f > 0 ? inv_distance[k] + f * (inv_distance[k + 1] - inv_distance[k]) : inv_distance[k];
  const double zd = RayPlaneDepthFromInverseDistance(reference, Vector2d(x + 0.5, y + 0.5),
                                                     planes[k].normal, invd);
  return std::isfinite(zd) && zd > 0 ? static_cast<float>(zd) : 0.0f;
}

std::vector<double> InverseDistances(const std::vector<SweepPlane>& planes) {
  std::vector<double> inv_distance(planes.size());
  for (std::size_t d = 0; d < planes.size(); ++d) inv_distance[d] = 1.0 / planes[d].distance;
  return inv_distance;
}

}  // namespace

void DomainPlaneIndexToDepth(const Camera& reference, const std::vector<SweepPlane>& planes,
                             double min_confidence, const PixelRect& rect,
                             ImageView<const float> plane_index, ImageView<const float> confidence,
                             ImageView<float> depth, int num_threads) {
  SKYSWEEP_CHECK(plane_index.width == rect.width() && plane_index.height == rect.height() &&
                 confidence.width == rect.width() && confidence.height == rect.height() &&
                 depth.width == rect.width() && depth.height == rect.height() && !planes.empty())
      << "domain depth conversion: map sizes differ from the rect";
  const std::vector<double> inv_distance = InverseDistances(planes);
  ParallelFor(0, rect.height(), 16, num_threads, [&](int y0, int y1) {
    for (int y = y0; y < y1; ++y) {
      for (int x = 0; x < rect.width(); ++x) {
        const float index = plane_index(x, y);
        depth(x, y) =
            confidence(x, y) >= min_confidence && index >= 0.0f
                ? DepthAt(reference, planes, inv_distance, rect.x0 + x, rect.y0 + y, index)
                : 0.0f;
      }
    }
  });
}

long long PlaneIndexToDepth(const Camera& reference, const std::vector<SweepPlane>& planes,
                            double min_confidence, ImageView<const float> plane_index,
                            ImageView<float> confidence, ImageView<float> depth) {
  const int w = reference.width(), h = reference.height();
  SKYSWEEP_CHECK(plane_index.width == w && plane_index.height == h && confidence.width == w &&
                 confidence.height == h && depth.width == w && depth.height == h && !planes.empty())
      << "depth conversion: map sizes differ from the camera";
  const std::vector<double> inv_distance = InverseDistances(planes);
  long long covered = 0;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      float& conf = confidence(x, y);
      float z = 0.0f;
      if (conf >= 0.0f) {
        ++covered;
        const float index = plane_index(x, y);
        if (conf >= min_confidence && index >= 0.0f) {
          z = DepthAt(reference, planes, inv_distance, x, y, index);
        }
      } else {
        conf = 0.0f;
      }
      depth(x, y) = z;
    }
  }
  return covered;
}

}  // namespace skysweep::depth
