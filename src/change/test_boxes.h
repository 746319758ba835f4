// Test helper of the change tests: an axis-aligned flat-roofed box building in model file
// coordinates, [x0, x1] x [y0, y1] x [z0, z1], 12 outward-wound triangles.
#pragma once

#include <string>

#include "skysweep/change/city_model.h"

namespace skysweep::change::test_support {

inline CityBuilding Box(const std::string& id, double x0, double y0, double x1, double y1,
                        double z1, double z0 = 0) {
  CityBuilding b;
  b.id = id;
  for (int c = 0; c < 8; ++c)
    b.vertices.emplace_back((c & 1) ? x1 : x0, (c & 2) ? y1 : y0, (c & 4) ? z1 : z0);
  const int quads[6][4] = {{4, 5, 7, 6}, {0, 1, 5, 4}, {1, 3, 7, 5},
                           {3, 2, 6, 7}, {2, 0, 4, 6}, {0, 2, 3, 1}};
  for (const auto& q : quads) {
    b.triangles.emplace_back(q[0], q[1], q[2]);
    b.triangles.emplace_back(q[0], q[2], q[3]);
  }
  return b;
}

}  // namespace skysweep::change::test_support
