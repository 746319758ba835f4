// Warp + cost + occlusion-aware subset aggregation: plane-induced homographies (Ruf et al. 2018,
// Sec. 3.2), Hamming distance of Census descriptors, min of the left / right subset sums (Kang et
// al. 2001). Nearest-neighbour sampling; an out-of-image sample costs a fixed 31 bits.
#include <cstdint>
#include <limits>
#include <vector>

#include "cost_kernel.h"
#include "skysweep/core/error.h"
#include "skysweep/core/parallel.h"
#include "stages.h"

namespace skysweep::depth {

void CostRowsAvx2(const CostInput& in, const PixelRect& rect, int y0, int y1, std::uint8_t* cost);
void CostRowsAvx512(const CostInput& in, const PixelRect& rect, int y0, int y1, std::uint8_t* cost);

namespace {
int PaddedPlanes(const WarpTable& t) { return static_cast<int>(t.h[0][0].size()); }

void CheckInput(const CostInput& in, const PixelRect& rect) {
  SKYSWEEP_CHECK(in.warps != nullptr && in.warps->num_planes > 0) << "no warp table";
  SKYSWEEP_CHECK(PaddedPlanes(*in.warps) % 16 == 0 &&
                 PaddedPlanes(*in.warps) >= in.warps->num_planes)
      << "warp table not padded";
  SKYSWEEP_CHECK(rect.x0 >= 0 && rect.y0 >= 0 && rect.x1 <= in.ref_census.width &&
                 rect.y1 <= in.ref_census.height && !rect.empty())
      << "cost rect outside the reference image";
  SKYSWEEP_CHECK(in.bands == nullptr ||
                 (in.bands->first.size() == static_cast<std::size_t>(rect.area()) &&
                  in.bands->start.size() == in.bands->first.size()))
      << "plane bands for " << (in.bands ? in.bands->first.size() : 0) << " of " << rect.area()
      << " pixels";
  for (int v = 0; v < 4; ++v) {
    SKYSWEEP_CHECK(in.census[v].width == in.warps->width[v] &&
                   in.census[v].height == in.warps->height[v])
        << "census / warp size mismatch for view " << v;
    // The SIMD kernels multiply row and stride as unsigned 32-bit values.
    SKYSWEEP_CHECK(in.census[v].stride >= in.census[v].width &&
                   in.census[v].stride <= std::numeric_limits<std::int32_t>::max())
        << "census stride of view " << v << " out of range";
    // The bilinear SIMD kernel indexes descriptors with int32.
    SKYSWEEP_CHECK(!in.bilinear ||
                   static_cast<long long>(in.census[v].stride) * in.census[v].height <=
                       std::numeric_limits<std::int32_t>::max())
        << "census of view " << v << " too large for bilinear sampling";
  }
}

void CostRowsScalar(const CostInput& in, const PixelRect& rect, int y0, int y1,
                    std::uint8_t* cost) {
  const int stride = PaddedPlanes(*in.warps);
  std::vector<float> rc(12 * stride);
  for (int y = y0; y < y1; ++y) {
    internal::CostRowConstants(*in.warps, y, stride, rc.data());
    for (int x = rect.x0; x < rect.x1; ++x) {
      const internal::PixelPlanes pp = internal::PixelPlanesOf(in, rect, x, y, cost);
      internal::CostPixelScalar(in, x, y, pp.first, pp.first + pp.count, rc.data(), stride, pp.out);
    }
  }
}
}  // namespace

void CostVolumeReference(const CostInput& in, const PixelRect& rect, std::uint8_t* cost) {
  CheckInput(in, rect);
  CostRowsScalar(in, rect, rect.y0, rect.y1, cost);
}

// Bilinear sampling runs the AVX2 kernel on AVX-512 CPUs too.
void CostVolume(const CostInput& in, const PixelRect& rect, std::uint8_t* cost, int num_threads,
                const std::function<void()>& until_free) {
  CheckInput(in, rect);
  const int level = SimdLevel();
  const auto rows = [&](int y0, int y1) {
    if (level >= 2 && !in.bilinear) {
      CostRowsAvx512(in, rect, y0, y1, cost);
    } else if (level >= 1) {
      CostRowsAvx2(in, rect, y0, y1, cost);
    } else {
      CostRowsScalar(in, rect, y0, y1, cost);
    }
  };
  ParallelFor(rect.y0, rect.y1, 4, num_threads, rows, until_free);
}

}  // namespace skysweep::depth
