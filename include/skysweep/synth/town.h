// Procedural towns for synthetic oblique aerial imagery: buildings, ground zones, cars, trees.
// Follows the scene content of the paper's semi-synthetic GoogleEarth set (Ruf et al., ISPRS 2018)
// procedurally; deviates in being fully synthetic (no photogrammetric mesh) with exact geometry.
//
// World frame: x east, y north, z up, metres; the ground is the plane z = 0 and the town is
// centred on the origin. Same seed + same options -> the same Town on every machine (own RNG).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "skysweep/core/error.h"

namespace skysweep::synth {

using Vector3f = Eigen::Vector3f;

struct TownOptions {
  // Side length of the built-up square, metres, [100, 3000]. Beyond it lie fields and woods.
  double size_m = 480.0;
  // Share of city blocks that receive buildings, [0, 1]; the rest become parks, fields, parking.
  double density = 0.75;
  // Storey range of apartment blocks (houses have 1-3 storeys), [1, 20], min <= max.
  int min_storeys = 2;
  int max_storeys = 12;
  // Share of free ground covered by trees and hedges, [0, 1].
  double vegetation = 0.35;
  // Cars per 100 m of road, [0, 40].
  double cars_per_100m = 6.0;
  // Side length of the surrounding ground square (fields, woods), metres, >= size_m.
  double ground_extent_m = 6000.0;

  // Empty when valid, else the first field at fault.
  FieldError Validate() const;
};
void to_json(nlohmann::json& j, const TownOptions& o);
void from_json(const nlohmann::json& j, TownOptions& o);

// Surface materials; each has a procedural texture (see materials.cc).
enum class Material : std::uint8_t {
  kGrass,
  kSoil,
  kField,
  kAsphalt,
  kRoad,
  kSidewalk,
  kParking,
  kPaving,  // ground
  kWallPlaster,
  kWallBrick,
  kWallConcrete,
  kWallGlass,  // facades
  kRoofTiles,
  kRoofGravel,
  kRoofMetal,  // roofs
  kBalcony,
  kCar,
  kCarGlass,
  kTreeCrown,
  kTrunk,
  kHedge,  // objects
  kCount
};
const char* ToString(Material m);

enum class BuildingKind : std::uint8_t { kDetached, kTerrace, kBlock };
enum class RoofKind : std::uint8_t { kFlat, kGabled, kHipped };
const char* ToString(BuildingKind k);
const char* ToString(RoofKind k);

// One triangle of the scene. Texture coordinates are affine in the world point X:
// u = u_axis.dot(X) + u_offset, v = v_axis.dot(X) + v_offset (metres along the surface), which
// makes texturing perspective-correct by construction (the renderer recovers X per sample).
struct SceneTriangle {
  Vector3f v[3];
  Vector3f u_axis = Vector3f::Zero(), v_axis = Vector3f::Zero();
  float u_offset = 0, v_offset = 0;
  Material material = Material::kGrass;
  std::uint16_t instance = 0;     // building instance id (1..), 0 = not a building
  std::uint32_t object_seed = 0;  // per-object colour / texture variation
};

// Axis-aligned rectangle [x0, x1] x [y0, y1] in world metres.
struct Rect2 {
  double x0 = 0, y0 = 0, x1 = 0, y1 = 0;
  bool Contains(double x, double y) const { return x >= x0 && x < x1 && y >= y0 && y < y1; }
};

struct Building {
  std::uint16_t id = 0;  // instance id (1..65535), as in the masks
  BuildingKind kind = BuildingKind::kDetached;
  RoofKind roof = RoofKind::kFlat;
  std::vector<Rect2> footprint;  // union of rectangles (rectangle, L, U, courtyard)
  int storeys = 1;
  double eave_height_m = 3.0;  // wall height
  double top_height_m = 3.0;   // highest point (ridge / parapet)
  Eigen::Vector3d bounds_min = Eigen::Vector3d::Zero(), bounds_max = Eigen::Vector3d::Zero();
};

// Flat ground patch of one material (ground materials are looked up per point, not meshed).
struct GroundPatch {
  Rect2 rect;
  Material material = Material::kGrass;
  std::uint32_t seed = 0;
  int axis = 0;  // texture orientation (rows of a field, markings of a road): 0 = x, 1 = y
};

// City blocks separated by a regular-ish street grid: street centre lines at x = road_x[i] and
// y = road_y[j], each road_width_m wide plus sidewalk_m on both sides.
struct GroundLayout {
  std::vector<double> road_x, road_y;
  double road_width_m = 10.0;
  double sidewalk_m = 3.0;
  Rect2 town;  // the built-up square
  // Patches inside blocks, grouped by block (block b = bx + by * (road_x.size() - 1) owns
  // patches [block_first_patch[b], block_first_patch[b + 1])); later patches win.
  std::vector<GroundPatch> patches;
  std::vector<int> block_first_patch;
  double extent_m = 6000.0;  // ground square side
  std::uint32_t seed = 0;
};

struct Town {
  std::uint64_t seed = 0;
  TownOptions options;
  std::vector<SceneTriangle> triangles;  // everything except the ground plane
  std::vector<Building> buildings;       // buildings[k].id == k + 1
  GroundLayout ground;

  // Ground material, patch and texture orientation at world (x, y) (the ground is z = 0):
  // roads / sidewalks from the street grid, then block patches, then the surrounding land.
  GroundPatch GroundAt(double x, double y) const;
};

// Builds the town of `seed`. Throws InputError when options.Validate() fails.
Town GenerateTown(const TownOptions& options, std::uint64_t seed);

}  // namespace skysweep::synth
