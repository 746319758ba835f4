// Helpers shared by the detect tests.
#pragma once

#include "skysweep/core/roi.h"

namespace skysweep::detect::testing {

// A building box (x0, y0)-(x1, y1) in pixels with detector score `s`.
inline Roi R(double x0, double y0, double x1, double y1, float s = 1) {
  return Roi{x0, y0, x1, y1, s, "building"};
}

}  // namespace skysweep::detect::testing
