// Path buffers of one SGM group (stages.h: the four paths of one sweep direction) in one scratch
// block, shared by the SIMD SGM kernels: the horizontal path's row of slots, the previous and
// current rows of the three paths from the row above, the zero slot (the predecessor of a path's
// first pixel), and the path minima of each of those rows. A slot is slot_size uint16 with the
// planes from `pad`. Internal linkage and no templates: included inside the kernels' target
// regions (simd_target.h).
#pragma once

#include <cstddef>
#include <cstdint>

namespace skysweep::depth::internal {
namespace {

struct SgmGroupRows {
  std::uint16_t* hrow;
  std::uint16_t* prev[3];
  std::uint16_t* cur[3];
  std::uint16_t* zero;
  std::uint16_t* hmin;
  std::uint16_t* mprev[3];
  std::uint16_t* mcur[3];
  std::uint16_t* end;  // the first element after the block (a kernel's own extras follow)

  // Elements of the block: 7 rows of slots + the zero slot + 7 rows of minima (+ 16 spare).
  static std::size_t Elements(int width, int slot_size) {
    return static_cast<std::size_t>(7 * width + 1) * slot_size + 7 * width + 16;
  }

  SgmGroupRows(std::uint16_t* buffer, int width, int slot_size) {
    const std::size_t row = static_cast<std::size_t>(width) * slot_size;
    hrow = buffer;
    for (int j = 0; j < 3; ++j) {
      prev[j] = buffer + (1 + j) * row;
      cur[j] = buffer + (4 + j) * row;
    }
    zero = buffer + 7 * row;
    hmin = zero + slot_size;
    for (int j = 0; j < 3; ++j) {
      mprev[j] = hmin + (1 + j) * width;
      mcur[j] = hmin + (4 + j) * width;
    }
    end = buffer + Elements(width, slot_size);
  }

  // The 4 paths at pixel x of a row (sign 1: from left, top-left, top, top-right; -1 mirrored):
  // the predecessor's slot (plane 0, at `pad`) or the zero slot where the path starts there, its
  // path minimum (0 at a start), its column (-1 at a start; row: j == 0 this one, else the one
  // before), and the slot the pixel writes.
  struct Predecessors {
    const std::uint16_t* slot[4];
    std::uint16_t min[4];
    int column[4];
    std::uint16_t* out[4];
  };
  Predecessors At(int x, int sign, int width, bool has_row, int slot_size, int pad) const {
    Predecessors p;
    const bool has_back = sign > 0 ? x > 0 : x < width - 1;
    const bool has_fwd = sign > 0 ? x < width - 1 : x > 0;
    const int back = x - sign, fwd = x + sign;
    const int columns[4] = {has_back ? back : -1, has_row && has_back ? back : -1, has_row ? x : -1,
                            has_row && has_fwd ? fwd : -1};
    const std::uint16_t* slots[4] = {hrow, prev[0], prev[1], prev[2]};
    const std::uint16_t* minima[4] = {hmin, mprev[0], mprev[1], mprev[2]};
    std::uint16_t* outs[4] = {hrow, cur[0], cur[1], cur[2]};
    for (int j = 0; j < 4; ++j) {
      const int c = columns[j];
      p.column[j] = c;
      p.slot[j] = c >= 0 ? slots[j] + static_cast<std::size_t>(c) * slot_size + pad : zero + pad;
      p.min[j] = c >= 0 ? minima[j][c] : 0;
      p.out[j] = outs[j] + static_cast<std::size_t>(x) * slot_size + pad;
    }
    return p;
  }

  // The previous / current rows swap after every row of the sweep.
  void NextRow() {
    for (int j = 0; j < 3; ++j) {
      std::uint16_t* r = prev[j];
      prev[j] = cur[j];
      cur[j] = r;
      std::uint16_t* m = mprev[j];
      mprev[j] = mcur[j];
      mcur[j] = m;
    }
  }
};

}  // namespace
}  // namespace skysweep::depth::internal
