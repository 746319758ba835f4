// Ray-plane depth of the winning planes (depth_conversion.h).
#include "depth/depth_conversion.h"

#include <cmath>

#include "skysweep/core/error.h"

namespace skysweep::depth {

long long PlaneIndexToDepth(const Camera& reference, const std::vector<SweepPlane>& planes,
                            double min_confidence, ImageView<const float> plane_index,
                            ImageView<float> confidence, ImageView<float> depth) {
  const int w = reference.width(), h = reference.height();
  SKYSWEEP_CHECK(plane_index.width == w && plane_index.height == h && confidence.width == w &&
                 confidence.height == h && depth.width == w && depth.height == h && !planes.empty())
      << "depth conversion: map sizes differ from the camera";
  const int num_planes = static_cast<int>(planes.size());
  std::vector<double> inv_distance(num_planes);
  for (int d = 0; d < num_planes; ++d) inv_distance[d] = 1.0 / planes[d].distance;
  long long covered = 0;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      float& conf = confidence(x, y);
      float z = 0.0f;
      if (conf >= 0.0f) {
        ++covered;
        const float index = plane_index(x, y);
        if (conf >= min_confidence && index >= 0.0f) {
          int k = static_cast<int>(std::floor(index));
          double f = index - k;
          if (k >= num_planes - 1) {
            k = num_planes - 1;
            f = 0;
          }
          const double invd = f > 0 ? inv_distance[k] + f * (inv_distance[k + 1] - inv_distance[k])
                                    : inv_distance[k];
          const double zd = RayPlaneDepthFromInverseDistance(reference, Vector2d(x + 0.5, y + 0.5),
                                                             planes[k].normal, invd);
          if (std::isfinite(zd) && zd > 0) z = static_cast<float>(zd);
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
