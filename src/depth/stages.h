// Stage kernels of the depth engine (libSGM-style split). Each stage has a plain scalar
// *Reference function (the test oracle) and an optimized function with the same signature plus a
// thread count; the optimized integer stages are bit-identical to their references.
//
// Memory layouts:
//  * Census: Image<uint64_t> views, one descriptor per pixel (stride in elements).
//  * Cost volume: uint8 [row][col][plane], packed (row stride = width * num_planes), in half-bits
//    (sum of two views' Hamming distances, 0..124; kOutsideCost when no subset sees the pixel).
//  * SGM sums: uint16 [row][col][plane], packed, sum over 8 paths of the path costs L_r.
#pragma once

#include <sys/mman.h>

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include "skysweep/core/error.h"
#include "skysweep/core/image.h"
#include "skysweep/core/roi.h"

namespace skysweep::depth {

// ---- Census 9x7 ------------------------------------------------------------------------------
// Bit order: window offsets in raster order (dy = -3..3, dx = -4..4, the centre skipped), each
// shifted in from the right, so the first offset ends up in bit 61. Bit = neighbour < centre.
// Border: neighbour coordinates are clamped into the image (replicated border).
constexpr int kCensusWidth = 9;
constexpr int kCensusHeight = 7;
constexpr int kCensusBits = kCensusWidth * kCensusHeight - 1;  // 62
void CensusReference(ImageView<const std::uint8_t> gray, ImageView<std::uint64_t> out);
void Census(ImageView<const std::uint8_t> gray, ImageView<std::uint64_t> out, int num_threads);
// The descriptors of the pixels of `rect` only (the same values as the whole-image transform
// there); the rest of `out` is left untouched. `dilation` 2: the window's offsets are doubled
// (dx * 2, dy * 2), for images upsampled 2x, so the window covers the same 9x7 source pixels.
void CensusReference(ImageView<const std::uint8_t> gray, ImageView<std::uint64_t> out,
                     const PixelRect& rect, int dilation = 1);
void Census(ImageView<const std::uint8_t> gray, ImageView<std::uint64_t> out, const PixelRect& rect,
            int num_threads, int dilation = 1);

// ---- Warp + cost + subset aggregation --------------------------------------------------------
// Per matching view v (0..3 = ref-2, ref-1, ref+1, ref+2) and plane p the homography H (row major,
// float) maps the reference pixel centre (x + 0.5, y + 0.5, 1) to homogeneous matching-image
// coordinates (u', v', w'). With r = 1 / w' (float), the sample is valid when w' > 0 and
// 0 <= u = u' * r < width_v, 0 <= v = v' * r < height_v; it then takes the descriptor of pixel
// (int(u), int(v)) (nearest neighbour, the pixel containing the point). Arithmetic (identical in
// every kernel, no FMA):
//   xc = float(x) + 0.5f; u' = h0 * xc + ru; v' = h3 * xc + rv; w' = h6 * xc + rw,
//   with row constants ru = h1 * yc + h2, rv = h4 * yc + h5, rw = h7 * yc + h8 (yc = y + 0.5f).
// Per view cost c_v = popcount(census_ref ^ census_v) (0..62), or "missing".
// Subset cost (left {ref-1, ref-2}, right {ref+1, ref+2}): both valid: c_a + c_b; one valid:
// c_valid + kMissingViewCost (the missing view counts as an uninformative 31 bits, so planes that
// leave the images are not favoured by a single lucky view); none: missing. Pixel cost = min over
// the non-missing subsets, kOutsideCost when both are missing. Range 0..124.
constexpr std::uint8_t kMissingViewCost = 31;  // half of the 62 Census bits
constexpr std::uint8_t kOutsideCost = 62;      // both views missing: 2 * kMissingViewCost
constexpr std::uint8_t kMissing = 0xFF;

struct WarpTable {
  int num_planes = 0;
  // h[v][k][p]: coefficient k (0..8, row major) of the homography of view v and plane p (SoA so
  // the SIMD kernels load 8 / 16 planes at once). Padded to a multiple of 16 planes (copies of
  // the last plane) so vector loads never run past the end.
  std::array<std::array<std::vector<float>, 9>, 4> h;
  std::array<int, 4> width{}, height{};
};

// Bilinear sampling (CostInput::bilinear): instead of the containing pixel's descriptor, the view
// cost is the bilinear interpolation of the Hamming costs of the four pixels around the sample:
// ub = u - 0.5f, vb = v - 0.5f, x0 = int(ub + 1.0f) - 1 (floor), fx = ub - float(x0) (same for
// y), indices clamped to the image, top = c00 + fx * (c10 - c00), bottom = c01 + fx * (c11 - c01),
// c = top + fy * (bottom - top) in float (ints converted), cost = int(c + 0.5f). Validity as above.
// Per-pixel plane bands of a band-limited sweep (coarse-to-fine): pixel i of a rect (row-major)
// takes the count[i] planes [first[i], first[i] + count[i]) (absolute plane indices, within the
// sweep's planes); its values in a band volume are the count[i] elements from start[i]
// (start = prefix sums of count, total = their sum). The SIMD kernels need counts that are
// multiples of 16.
struct PlaneBands {
  std::vector<std::uint16_t> first, count;
  std::vector<std::uint32_t> start;
  int max_count = 0;
  std::size_t total = 0;
  // Sets start, total and max_count from count.
  void Pack() {
    start.resize(count.size());
    total = 0;
    max_count = 0;
    for (std::size_t i = 0; i < count.size(); ++i) {
      start[i] = static_cast<std::uint32_t>(total);
      total += count[i];
      max_count = count[i] > max_count ? count[i] : max_count;
    }
  }
};

struct CostInput {
  ImageView<const std::uint64_t> ref_census;
  std::array<ImageView<const std::uint64_t>, 4> census;  // matching views, same order as WarpTable
  const WarpTable* warps = nullptr;
  bool bilinear = false;  // bilinear sampling of the view costs (above); false = nearest
  // Band-limited sweep (coarse-to-fine): the planes of each pixel of the rect (PlaneBands);
  // nullptr = every plane.
  const PlaneBands* bands = nullptr;
};

// Fills cost[(y - rect.y0) * rect.width() * P + (x - rect.x0) * P + p] for the pixels of `rect`
// (reference-image coordinates) and all P = warps->num_planes planes; with in.bands, the band
// volume: cost[start[i] + b] = the cost of plane first[i] + b of pixel i. A band's costs equal the
// full volume's at its planes.
void CostVolumeReference(const CostInput& in, const PixelRect& rect, std::uint8_t* cost);
// `until_free`: the workers other than the calling thread start once it returns (ParallelFor's
// late workers); the result is the same.
void CostVolume(const CostInput& in, const PixelRect& rect, std::uint8_t* cost, int num_threads,
                const std::function<void()>& until_free = {});

// ---- SGM, 8 paths ----------------------------------------------------------------------------
// L_r(p, d) = C(p, d) + min(L_r(p - r, d), L_r(p - r, d +- 1) + P1, min_k L_r(p - r, k) + P2(p))
//             - min_k L_r(p - r, k);   L_r(p, d) = C(p, d) at the first pixel of a path.
// P2(p) = p1 where line_mask(p) != 0, else p2 (penalties in the cost volume's half-bit units).
// sum(p, d) = sum of L_r over the 8 directions (dx, dy) in {-1, 0, 1}^2 \ {0}. Requires
// 8 * (124 + p2) < 65536 so nothing saturates. line_mask: width * height bytes or nullptr.
// Penalties in the cost volume's half-bit units: twice DepthOptions::p1 / p2 (bits per view).
struct SgmParams {
  int p1_half_bits = 10;
  int p2_half_bits = 100;
};
void SgmReference(const std::uint8_t* cost, int width, int height, int num_planes,
                  const std::uint8_t* line_mask, const SgmParams& params, std::uint16_t* sum);

// Growable scratch array without value-initialisation (no zeroing pass over hundreds of MB; every
// element is written before it is read). Grows on demand, never shrinks.
// It reserves address space for twice what is asked (whole 2 MiB pages, so the kernel can align
// the mapping for them), advises it as transparent huge pages (where the kernel offers them) and
// populates only the elements asked for so far, in one call per growth (MADV_POPULATE_WRITE;
// touching a byte per page where the kernel lacks it). A first run thus pays a few hundred 2 MiB
// faults instead of one fault per 4 KiB, and a request that grows within the reservation (the
// coarse pass's volume, then the larger band volume) keeps the pages it already has.
template <typename T>
class ScratchArray {
 public:
  T* Get(std::size_t n) {
    const std::size_t bytes = RoundUpToHugePage(n * sizeof(T));
    if (bytes > reserved_) Reserve(2 * bytes);
    if (bytes > populated_) {
      Populate(reinterpret_cast<char*>(data_.get()) + populated_, bytes - populated_);
      populated_ = bytes;
    }
    return data_.get();
  }
  std::size_t size() const { return populated_ / sizeof(T); }

 private:
  static constexpr std::size_t kHugePage = std::size_t{2} << 20;
  static std::size_t RoundUpToHugePage(std::size_t bytes) {
    return (bytes + kHugePage - 1) / kHugePage * kHugePage;
  }
  void Reserve(std::size_t bytes) {
    void* p = mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    SKYSWEEP_CHECK(p != MAP_FAILED) << "cannot allocate " << bytes << " bytes of depth scratch";
#ifdef MADV_HUGEPAGE
    madvise(p, bytes, MADV_HUGEPAGE);
#endif
    data_ = std::unique_ptr<T, Unmap>(static_cast<T*>(p), Unmap{bytes});
    reserved_ = bytes;
    populated_ = 0;
  }
  static void Populate(char* p, std::size_t bytes) {
#ifdef MADV_POPULATE_WRITE
    if (madvise(p, bytes, MADV_POPULATE_WRITE) == 0) return;
#endif
    for (std::size_t i = 0; i < bytes; i += 4096) p[i] = 0;
  }
  struct Unmap {
    std::size_t bytes = 0;
    void operator()(T* p) const { munmap(p, bytes); }
  };
  std::unique_ptr<T, Unmap> data_;
  std::size_t reserved_ = 0, populated_ = 0;
};

// Optimized SGM: scratch for the path buffers (a few rows per path group) is owned by the caller
// and reused; the sums are accumulated in `sum` itself, so the SGM needs no second volume.
struct SgmScratch {
  ScratchArray<std::uint16_t> buffer;  // path rows and minima of the two sweeps
};
void Sgm(const std::uint8_t* cost, int width, int height, int num_planes,
         const std::uint8_t* line_mask, const SgmParams& params, std::uint16_t* sum,
         SgmScratch* scratch, int num_threads);

// ---- Band-limited SGM (coarse-to-fine) -------------------------------------------------------
// The recursion above over per-pixel plane bands (PlaneBands of the width x height rect; cost and
// sum are band volumes). A predecessor's path cost at an absolute plane outside its band is
// infinite, so
//   L_r(p, d) = C(p, d) + min(L_r(q, d), L_r(q, d +- 1) + P1, min_k L_r(q, k) + P2(p)) - min_k
//   L_r(q, k)
// with q = p - r, the terms of planes outside q's band left out (the P2 term always exists) and
// the minima over q's band. With every band the full plane range it is SgmReference. Same
// penalties limit as Sgm.
void SgmBandReference(const std::uint8_t* cost, const PlaneBands& bands, int width, int height,
                      const std::uint8_t* line_mask, const SgmParams& params, std::uint16_t* sum);
// Optimized: counts multiples of 16 (AVX2, also on AVX-512 CPUs); otherwise, and at SIMD level 0,
// the reference. Bit-identical to it.
void SgmBand(const std::uint8_t* cost, const PlaneBands& bands, int width, int height,
             const std::uint8_t* line_mask, const SgmParams& params, std::uint16_t* sum,
             SgmScratch* scratch, int num_threads);

// ---- Winner-take-all + refinement + confidence -----------------------------------------------
// Plateau rule: first = the lowest index of the minimum S1, [first, last] the run of equal values
// that follows; best = first + (last - first) / 2 (nearest-neighbour sampling makes costs
// piecewise constant over planes finer than a pixel, so a lowest-index rule would bias towards
// near planes). With refine and refinable[best] != 0 (both
// neighbours exist and belong to the same plane set), index = best + delta,
// delta = (s[-1] - s[+1]) / (2 * (s[-1] - 2 s[0] + s[+1])) in float, clamped to [-0.5, 0.5]
// (0 when the denominator is 0). confidence = (S2 - S1) / S2 (float; 0 when S2 = 0) with S2 the
// minimum over d outside [first - 1, last + 1] (S1 when no plane is left).
// Outputs are written to row y, column x of plane_index / confidence (views of width x height).
void WtaReference(const std::uint16_t* sum, int width, int height, int num_planes,
                  const std::uint8_t* refinable, bool refine, ImageView<float> plane_index,
                  ImageView<float> confidence);
void Wta(const std::uint16_t* sum, int width, int height, int num_planes,
         const std::uint8_t* refinable, bool refine, ImageView<float> plane_index,
         ImageView<float> confidence, int num_threads);
// WTA over per-pixel bands (a band volume, as for SgmBand): the rule above within each pixel's
// band, the winner's index absolute (first[i] + band index); refinement needs both neighbours
// inside the band and refinable[first[i] + best] (indexed by absolute plane); S2 is taken over
// the band.
void WtaBandReference(const std::uint16_t* sum, const PlaneBands& bands, int width, int height,
                      const std::uint8_t* refinable, bool refine, ImageView<float> plane_index,
                      ImageView<float> confidence);
void WtaBand(const std::uint16_t* sum, const PlaneBands& bands, int width, int height,
             const std::uint8_t* refinable, bool refine, ImageView<float> plane_index,
             ImageView<float> confidence, int num_threads);

// ---- 3x3 median over valid pixels --------------------------------------------------------------
// out(x, y) = 0 where in(x, y) is invalid (0 or non-finite); else the median of the valid values
// of the 3x3 window (window clipped at the border; even count: the lower of the two middle ones).
void Median3x3Reference(ImageView<const float> in, ImageView<float> out);
void Median3x3(ImageView<const float> in, ImageView<float> out, int num_threads);

// Runtime dispatch: 2 = AVX-512 (F, BW, VPOPCNTDQ), 1 = AVX2 (+FMA, POPCNT), 0 = scalar; the
// detected level capped by SetSimdLevelCap (initially by SKYSWEEP_SIMD=scalar|avx2|avx512).
int SimdLevel();
// Caps SimdLevel() at `level` (0..2) for the whole process; returns the previous cap. For tests
// that compare the kernels of each instruction set on one machine.
int SetSimdLevelCap(int level);

}  // namespace skysweep::depth
