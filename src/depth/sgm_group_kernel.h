// The SIMD SGM group kernel (stages.h: one group of four paths, forward from left, top-left, top,
// top-right, or the mirrored backward group, over a range of rows of its sweep), written once over
// the vector of `Lanes` (sgm_avx2.cc: 16 planes per vector, sgm_avx512.cc: 32): uint16 path costs
// with saturated neighbour terms, stored into or added to the sums. Bit-identical to SgmReference
// (exact integer arithmetic, no saturation occurs for valid penalties). Internal linkage, the
// template's instantiations included: include inside a target region only (simd_target.h), after
// the baseline headers (stages.h).
#pragma once

#include <cstddef>
#include <cstdint>

#include "sgm_group_rows.h"
#include "stages.h"

namespace skysweep::depth::internal {
namespace {

// Each pixel slot holds [kSgmPad][num_planes][kSgmPad] uint16; pads are 0xFFFF so the d-1 / d+1
// unaligned loads at the ends see "infinite" neighbours.
constexpr int kSgmPad = 16;
inline int SgmSlotSize(int num_planes) { return num_planes + 2 * kSgmPad; }

// Lanes: Vec holds kPlanes uint16 planes; Broadcast(v), LoadCosts(c) (kPlanes uint8 costs
// widened), Load(p) / Store(p, v) (unaligned), Zero(), Min / Add (uint16, wrapping add),
// Step(prev, cost, p1, min_prev, min_prev_p2) (one path's recursion, sgm_avx2_step.h) and
// HorizontalMin(v). num_planes % Lanes::kPlanes == 0; `buffer` holds the SgmGroupRows block of
// SgmSlotSize(num_planes) slots, and row_begin > 0 continues the state the rows before left there.
template <typename Lanes>
void SgmGroupKernel(const std::uint8_t* cost, int width, int height, int num_planes,
                    const std::uint8_t* line_mask, const SgmParams& params, int sign, int row_begin,
                    int row_end, bool accumulate, std::uint16_t* sum, std::uint16_t* buffer) {
  using Vec = typename Lanes::Vec;
  const int D = num_planes, Ds = SgmSlotSize(D), w = width, S = sign;
  SgmGroupRows rows(buffer, w, Ds);
  std::uint16_t* const zero = rows.zero;
  std::uint16_t* const hmin = rows.hmin;
  if (row_begin == 0) {
    // Pads of every slot = 0xFFFF, the zero slot's planes = 0.
    for (std::size_t s = 0; s < static_cast<std::size_t>(7 * w + 1); ++s) {
      std::uint16_t* slot = buffer + s * Ds;
      for (int i = 0; i < kSgmPad; ++i) slot[i] = slot[kSgmPad + D + i] = 0xFFFF;
    }
    for (int d = 0; d < D; ++d) zero[kSgmPad + d] = 0;
  }
  // The previous / current row buffers alternate every row: after an odd number of rows the
  // previous row of the sweep is in cur[].
  if (row_begin % 2 != 0) rows.NextRow();
  const Vec p1v = Lanes::Broadcast(params.p1_half_bits);

  for (int yi = row_begin; yi < row_end; ++yi) {
    const int y = S > 0 ? yi : height - 1 - yi;
    const bool has_row = yi > 0;
    for (int xi = 0; xi < w; ++xi) {
      const int x = S > 0 ? xi : w - 1 - xi;
      const std::size_t i = static_cast<std::size_t>(y) * w + x;
      const std::uint8_t* c = cost + i * D;
      const int p2 =
          (line_mask != nullptr && line_mask[i] != 0) ? params.p1_half_bits : params.p2_half_bits;
      // Predecessors of the 4 paths: (x - S, y), (x - S, y - S), (x, y - S), (x + S, y - S).
      const SgmGroupRows::Predecessors q = rows.At(x, S, w, has_row, Ds, kSgmPad);
      const std::uint16_t* const* pr = q.slot;
      const std::uint16_t* pm = q.min;
      std::uint16_t* const* out = q.out;
      Vec mins[4], mp[4], mp2[4];
      for (int j = 0; j < 4; ++j) {
        mins[j] = Lanes::Broadcast(-1);
        mp[j] = Lanes::Broadcast(pm[j]);
        mp2[j] = Lanes::Broadcast(pm[j] + p2);
      }
      std::uint16_t* s = sum + i * D;
      for (int k = 0; k < D; k += Lanes::kPlanes) {
        const Vec cv = Lanes::LoadCosts(c + k);
        Vec acc = accumulate ? Lanes::Load(s + k) : Lanes::Zero();
        for (int j = 0; j < 4; ++j) {
          const Vec l = Lanes::Step(pr[j] + k, cv, p1v, mp[j], mp2[j]);
          Lanes::Store(out[j] + k, l);
          mins[j] = Lanes::Min(mins[j], l);
          acc = Lanes::Add(acc, l);
        }
        Lanes::Store(s + k, acc);
      }
      hmin[x] = Lanes::HorizontalMin(mins[0]);
      for (int j = 0; j < 3; ++j) rows.mcur[j][x] = Lanes::HorizontalMin(mins[j + 1]);
    }
    rows.NextRow();
  }
}

}  // namespace
}  // namespace skysweep::depth::internal
