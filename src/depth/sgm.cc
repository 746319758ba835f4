// Semi-global matching over the plane-index dimension, 8 paths (Hirschmueller, PAMI 2008), with
// the paper's LSD-adaptive P2 (P2 := P1 on line-segment pixels, Ruf et al. 2018, Sec. 3.2).
// Deviation: none in the recursion; costs are the engine's half-bit integers (stages.h).
#include <algorithm>
#include <vector>

#include "skysweep/core/error.h"
#include "skysweep/core/parallel.h"
#include "stages.h"

namespace skysweep::depth {

// One group of four paths over rows [row_begin, row_end) of its sweep (sign 1: forward, row r is
// image row r; -1: backward, row r is image row height - 1 - r), continuing the path state kept in
// `buffer` (initialised at row 0). accumulate: sum += the group's path costs, else sum = them.
void SgmGroupAvx2(const std::uint8_t* cost, int width, int height, int num_planes,
                  const std::uint8_t* line_mask, const SgmParams& params, int sign, int row_begin,
                  int row_end, bool accumulate, std::uint16_t* sum, std::uint16_t* buffer);
void SgmGroupAvx512(const std::uint8_t* cost, int width, int height, int num_planes,
                    const std::uint8_t* line_mask, const SgmParams& params, int sign, int row_begin,
                    int row_end, bool accumulate, std::uint16_t* sum, std::uint16_t* buffer);
std::size_t SgmGroupBufferElements(int width, int num_planes);
// The band-limited group (stages.h, SgmBand), same contract as SgmGroupAvx2.
void SgmBandGroupAvx2(const std::uint8_t* cost, const PlaneBands& bands, int width, int height,
                      const std::uint8_t* line_mask, const SgmParams& params, int sign,
                      int row_begin, int row_end, bool accumulate, std::uint16_t* sum,
                      std::uint16_t* buffer);
std::size_t SgmBandGroupBufferElements(int width, int max_band);

namespace {
void CheckParams(int width, int height, int num_planes, const SgmParams& params) {
  SKYSWEEP_CHECK(width > 0 && height > 0 && num_planes > 0) << "sgm size";
  const int p1 = params.p1_half_bits, p2 = params.p2_half_bits;
  SKYSWEEP_CHECK(p1 >= 0 && p2 >= p1 && 8 * (124 + p2) < 65536)
      << "sgm penalties p1_half_bits=" << p1 << " p2_half_bits=" << p2;
}

// The 8 paths of the references, one after the other, each pixel after its predecessor on the
// path: visit(i, j) with the pixel's index i (row-major) and its predecessor's j, or
// j == kPathStart where the path starts at the pixel (its predecessor is outside the image).
constexpr std::size_t kPathStart = static_cast<std::size_t>(-1);
template <typename Visit>
void ForEachPathPixel(int width, int height, const Visit& visit) {
  for (int dy = -1; dy <= 1; ++dy) {
    for (int dx = -1; dx <= 1; ++dx) {
      if (dx == 0 && dy == 0) continue;
      for (int yi = 0; yi < height; ++yi) {
        const int y = dy >= 0 ? yi : height - 1 - yi;
        for (int xi = 0; xi < width; ++xi) {
          const int x = dx >= 0 ? xi : width - 1 - xi;
          const int px = x - dx, py = y - dy;
          const bool start = px < 0 || py < 0 || px >= width || py >= height;
          visit(static_cast<std::size_t>(y) * width + x,
                start ? kPathStart : static_cast<std::size_t>(py) * width + px);
        }
      }
    }
  }
}

// The forward group (4 paths from the top / left) and the backward group (the mirrored 4) run
// concurrently and add into the one `sum` volume, without a second volume: in phase 0 the
// forward group stores the top half of the rows and the backward group the bottom half; in
// phase 1 each adds into the half the other stored. The two groups never touch the same row at
// the same time, and integer sums make the result independent of the thread count.
// run_group(sign, row_begin, row_end, accumulate, buffer) runs one group over rows of its sweep.
template <typename RunGroup>
void RunPathGroups(int height, std::size_t group_elements, SgmScratch* scratch, int num_threads,
                   const RunGroup& run_group) {
  std::uint16_t* buffer = scratch->buffer.Get(2 * group_elements);
  const int top = height / 2;
  const int first_rows[2] = {top, height - top};  // rows of each group's sweep in phase 0
  for (int phase = 0; phase < 2; ++phase) {
    ParallelFor(0, 2, 1, num_threads, [&](int g0, int g1) {
      for (int g = g0; g < g1; ++g) {
        const int begin = phase == 0 ? 0 : first_rows[g];
        const int end = phase == 0 ? first_rows[g] : height;
        run_group(g == 0 ? 1 : -1, begin, end, phase == 1, buffer + g * group_elements);
      }
    });
  }
}
}  // namespace

void SgmReference(const std::uint8_t* cost, int width, int height, int num_planes,
                  const std::uint8_t* line_mask, const SgmParams& params, std::uint16_t* sum) {
  CheckParams(width, height, num_planes, params);
  const int D = num_planes;
  const std::size_t n = static_cast<std::size_t>(width) * height;
  std::fill(sum, sum + n * D, std::uint16_t{0});
  std::vector<std::uint16_t> L(n * D);
  std::vector<int> min_l(n);
  ForEachPathPixel(width, height, [&](std::size_t i, std::size_t j) {
    const std::uint8_t* c = cost + i * D;
    std::uint16_t* l = L.data() + i * D;
    if (j == kPathStart) {
      for (int d = 0; d < D; ++d) l[d] = c[d];
    } else {
      const std::uint16_t* prev = L.data() + j * D;
      const int mp = min_l[j];
      const int p2 =
          (line_mask != nullptr && line_mask[i] != 0) ? params.p1_half_bits : params.p2_half_bits;
      for (int d = 0; d < D; ++d) {
        int v = std::min<int>(prev[d], mp + p2);
        if (d > 0) v = std::min(v, prev[d - 1] + params.p1_half_bits);
        if (d + 1 < D) v = std::min(v, prev[d + 1] + params.p1_half_bits);
        l[d] = static_cast<std::uint16_t>(c[d] + v - mp);
      }
    }
    min_l[i] = *std::min_element(l, l + D);
    for (int d = 0; d < D; ++d) sum[i * D + d] = static_cast<std::uint16_t>(sum[i * D + d] + l[d]);
  });
}

void Sgm(const std::uint8_t* cost, int width, int height, int num_planes,
         const std::uint8_t* line_mask, const SgmParams& params, std::uint16_t* sum,
         SgmScratch* scratch, int num_threads) {
  CheckParams(width, height, num_planes, params);
  if (SimdLevel() < 1 || num_planes % 16 != 0) {
    SgmReference(cost, width, height, num_planes, line_mask, params, sum);
    return;
  }
  const bool avx512 = SimdLevel() >= 2 && num_planes % 32 == 0;
  RunPathGroups(height, SgmGroupBufferElements(width, num_planes), scratch, num_threads,
                [&](int sign, int begin, int end, bool accumulate, std::uint16_t* buf) {
                  if (avx512) {
                    SgmGroupAvx512(cost, width, height, num_planes, line_mask, params, sign, begin,
                                   end, accumulate, sum, buf);
                  } else {
                    SgmGroupAvx2(cost, width, height, num_planes, line_mask, params, sign, begin,
                                 end, accumulate, sum, buf);
                  }
                });
}

void SgmBandReference(const std::uint8_t* cost, const PlaneBands& bands, int width, int height,
                      const std::uint8_t* line_mask, const SgmParams& params, std::uint16_t* sum) {
  CheckParams(width, height, bands.max_count, params);
  constexpr int kInfinite = 1 << 20;
  const std::size_t n = static_cast<std::size_t>(width) * height;
  SKYSWEEP_CHECK(bands.count.size() == n) << "sgm bands for " << bands.count.size() << " pixels";
  std::fill(sum, sum + bands.total, std::uint16_t{0});
  std::vector<std::uint16_t> L(bands.total);
  std::vector<int> min_l(n);
  ForEachPathPixel(width, height, [&](std::size_t i, std::size_t j) {
    const int B = bands.count[i];
    const std::uint8_t* c = cost + bands.start[i];
    std::uint16_t* l = L.data() + bands.start[i];
    if (j == kPathStart) {
      for (int b = 0; b < B; ++b) l[b] = c[b];
    } else {
      const std::uint16_t* prev = L.data() + bands.start[j];
      const int prev_count = bands.count[j];
      const int shift = static_cast<int>(bands.first[i]) - static_cast<int>(bands.first[j]);
      // The predecessor's path cost at absolute plane first[i] + b + s.
      const auto prev_at = [&](int b, int s) {
        const int k = b + s + shift;
        return k >= 0 && k < prev_count ? static_cast<int>(prev[k]) : kInfinite;
      };
      const int mp = min_l[j];
      const int p2 =
          (line_mask != nullptr && line_mask[i] != 0) ? params.p1_half_bits : params.p2_half_bits;
      for (int b = 0; b < B; ++b) {
        int v = std::min(prev_at(b, 0), mp + p2);
        v = std::min(v, prev_at(b, -1) + params.p1_half_bits);
        v = std::min(v, prev_at(b, 1) + params.p1_half_bits);
        l[b] = static_cast<std::uint16_t>(c[b] + v - mp);
      }
    }
    min_l[i] = *std::min_element(l, l + B);
    std::uint16_t* s = sum + bands.start[i];
    for (int b = 0; b < B; ++b) s[b] = static_cast<std::uint16_t>(s[b] + l[b]);
  });
}

void SgmBand(const std::uint8_t* cost, const PlaneBands& bands, int width, int height,
             const std::uint8_t* line_mask, const SgmParams& params, std::uint16_t* sum,
             SgmScratch* scratch, int num_threads) {
  CheckParams(width, height, bands.max_count, params);
  const bool multiples_of_16 = std::all_of(bands.count.begin(), bands.count.end(),
                                           [](std::uint16_t c) { return c % 16 == 0 && c > 0; });
  if (SimdLevel() < 1 || !multiples_of_16) {
    SgmBandReference(cost, bands, width, height, line_mask, params, sum);
    return;
  }
  RunPathGroups(height, SgmBandGroupBufferElements(width, bands.max_count), scratch, num_threads,
                [&](int sign, int begin, int end, bool accumulate, std::uint16_t* buf) {
                  SgmBandGroupAvx2(cost, bands, width, height, line_mask, params, sign, begin, end,
                                   accumulate, sum, buf);
                });
}

}  // namespace skysweep::depth
