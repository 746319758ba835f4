// Procedural surface textures (albedo, linear RGB) of the synth materials: value noise, bricks,
// tiles, window grids, road markings, crop rows. Lambertian only (view-independent), so a surface
// point has the same colour in every view, which the ground-truth consistency test relies on.
#pragma once

#include <Eigen/Core>
#include <cstdint>

#include "skysweep/synth/town.h"

namespace skysweep::synth::internal {

struct SurfacePoint {
  Material material = Material::kGrass;
  float u = 0, v = 0;                            // texture coordinates of the triangle (town.h)
  Eigen::Vector3f X = Eigen::Vector3f::Zero();   // world point
  Eigen::Vector3f n = Eigen::Vector3f::UnitZ();  // unit normal
  std::uint32_t seed = 0;                        // object seed
  const GroundPatch* patch = nullptr;            // ground materials only
};

// Linear-RGB albedo in [0, 1].
Eigen::Vector3f Albedo(const SurfacePoint& p);

}  // namespace skysweep::synth::internal
