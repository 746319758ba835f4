// Procedural town generation: a street grid, blocks zoned as detached houses, terraces, apartment
// blocks, parks, fields and parking lots, with cars, trees and hedges. Scene content follows the
// GoogleEarth scenes of Ruf et al. (ISPRS 2018); geometry is low-poly (boxes, prisms) so that
// rendering stays fast, and fine detail comes from procedural textures instead.
#include "skysweep/synth/town.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <sstream>

#include "random.h"
#include "skysweep/core/error.h"
#include "skysweep/core/json_checked.h"

namespace skysweep::synth {

using ::skysweep::internal::JsonValue;
using ::skysweep::internal::RejectUnknownKeys;

using internal::Rng;

// ---------------------------------------------------------------------------------------------
// Options

FieldError TownOptions::Validate() const {
  if (!(size_m >= 100 && size_m <= 3000)) {
    return InvalidField("size_m") << "= " << size_m << " must be in [100, 3000]";
  }
  if (!(density >= 0 && density <= 1)) {
    return InvalidField("density") << "= " << density << " must be in [0, 1]";
  }
  if (min_storeys < 1 || min_storeys > 20) {
    return InvalidField("min_storeys") << "= " << min_storeys << " must be in [1, 20]";
  }
  if (max_storeys < min_storeys || max_storeys > 20) {
    return InvalidField("max_storeys") << "= " << max_storeys << " must be in [" << min_storeys
                                       << ", 20] (storeys: not below min_storeys)";
  }
  if (!(vegetation >= 0 && vegetation <= 1)) {
    return InvalidField("vegetation") << "= " << vegetation << " must be in [0, 1]";
  }
  if (!(cars_per_100m >= 0 && cars_per_100m <= 40)) {
    return InvalidField("cars_per_100m") << "= " << cars_per_100m << " must be in [0, 40]";
  }
  if (!(ground_extent_m >= size_m && ground_extent_m <= 100000)) {
    return InvalidField("ground_extent_m") << "= " << ground_extent_m << " must be in [" << size_m
                                           << ", 100000] (not below size_m)";
  }
  return {};
}

void to_json(nlohmann::json& j, const TownOptions& o) {
  j = nlohmann::json{{"size_m", o.size_m},
                     {"density", o.density},
                     {"min_storeys", o.min_storeys},
                     {"max_storeys", o.max_storeys},
                     {"vegetation", o.vegetation},
                     {"cars_per_100m", o.cars_per_100m},
                     {"ground_extent_m", o.ground_extent_m}};
}
void from_json(const nlohmann::json& j, TownOptions& o) {
  TownOptions d;
  RejectUnknownKeys(j, nlohmann::json(d), "town option");
  o.size_m = JsonValue(j, "size_m", d.size_m);
  o.density = JsonValue(j, "density", d.density);
  o.min_storeys = JsonValue(j, "min_storeys", d.min_storeys);
  o.max_storeys = JsonValue(j, "max_storeys", d.max_storeys);
  o.vegetation = JsonValue(j, "vegetation", d.vegetation);
  o.cars_per_100m = JsonValue(j, "cars_per_100m", d.cars_per_100m);
  o.ground_extent_m = JsonValue(j, "ground_extent_m", d.ground_extent_m);
}

const char* ToString(Material m) {
  static const char* kNames[] = {
      "grass",      "soil",    "field", "asphalt",   "road",       "sidewalk",   "parking",
      "paving",     "plaster", "brick", "concrete",  "glass",      "roof_tiles", "roof_gravel",
      "roof_metal", "balcony", "car",   "car_glass", "tree_crown", "trunk",      "hedge"};
  const int i = static_cast<int>(m);
  return i >= 0 && i < static_cast<int>(Material::kCount) ? kNames[i] : "unknown";
}
const char* ToString(BuildingKind k) {
  switch (k) {
    case BuildingKind::kDetached:
      return "detached";
    case BuildingKind::kTerrace:
      return "terrace";
    case BuildingKind::kBlock:
      return "block";
  }
  return "unknown";
}
const char* ToString(RoofKind k) {
  switch (k) {
    case RoofKind::kFlat:
      return "flat";
    case RoofKind::kGabled:
      return "gabled";
    case RoofKind::kHipped:
      return "hipped";
  }
  return "unknown";
}

// ---------------------------------------------------------------------------------------------
// Ground lookup

namespace {

// Index i with v[i] <= x < v[i + 1], or -1 / size-1 outside.
int Bracket(const std::vector<double>& v, double x) {
  const auto it = std::upper_bound(v.begin(), v.end(), x);
  return static_cast<int>(it - v.begin()) - 1;
}

}  // namespace

GroundPatch Town::GroundAt(double x, double y) const {
  const GroundLayout& g = ground;
  const double half_road = 0.5 * g.road_width_m;
  const double outer = half_road + g.sidewalk_m;
  GroundPatch p;
  p.seed = g.seed;
  const bool in_town = x >= g.town.x0 - outer && x < g.town.x1 + outer && y >= g.town.y0 - outer &&
                       y < g.town.y1 + outer;
  if (in_town && !g.road_x.empty() && !g.road_y.empty()) {
    // Nearest street lines.
    int ix = Bracket(g.road_x, x), iy = Bracket(g.road_y, y);
    auto nearest = [](const std::vector<double>& v, int i, double t, double* dist) {
      int best = std::clamp(i, 0, static_cast<int>(v.size()) - 1);
      if (i + 1 < static_cast<int>(v.size()) && i >= 0 &&
          std::abs(v[i + 1] - t) < std::abs(v[i] - t))
        best = i + 1;
      if (i < 0) best = 0;
      *dist = t - v[best];
      return best;
    };
    double dx, dy;
    const int nx = nearest(g.road_x, ix, x, &dx);
    const int ny = nearest(g.road_y, iy, y, &dy);
    const bool on_x_road = std::abs(dx) < half_road;  // road running north-south at x = road_x
    const bool on_y_road = std::abs(dy) < half_road;
    if (on_x_road || on_y_road) {
      p.material = on_x_road && on_y_road ? Material::kAsphalt : Material::kRoad;
      if (on_x_road && !on_y_road) {
        p.axis = 1;
        p.rect = {g.road_x[nx] - half_road, g.road_y.front(), g.road_x[nx] + half_road,
                  g.road_y.back()};
        // Distance to the crossing ahead (zebra crossings next to junctions).
        p.seed = static_cast<std::uint32_t>(std::abs(dy) < outer + 4.0 ? 1 : 0);
      } else if (on_y_road && !on_x_road) {
        p.axis = 0;
        p.rect = {g.road_x.front(), g.road_y[ny] - half_road, g.road_x.back(),
                  g.road_y[ny] + half_road};
        p.seed = static_cast<std::uint32_t>(std::abs(dx) < outer + 4.0 ? 1 : 0);
      } else {
        p.rect = {g.road_x[nx] - half_road, g.road_y[ny] - half_road, g.road_x[nx] + half_road,
                  g.road_y[ny] + half_road};
      }
      return p;
    }
    if (std::abs(dx) < outer || std::abs(dy) < outer) {
      p.material = Material::kSidewalk;
      p.axis = std::abs(dx) < outer ? 1 : 0;
      p.rect = {x - 1, y - 1, x + 1, y + 1};
      return p;
    }
    // Inside a block.
    const int bxn = static_cast<int>(g.road_x.size()) - 1;
    const int byn = static_cast<int>(g.road_y.size()) - 1;
    if (ix >= 0 && iy >= 0 && ix < bxn && iy < byn && !g.block_first_patch.empty()) {
      const int b = ix + iy * bxn;
      for (int k = g.block_first_patch[b + 1] - 1; k >= g.block_first_patch[b]; --k) {
        if (g.patches[k].rect.Contains(x, y)) return g.patches[k];
      }
      p.material = Material::kGrass;
      p.rect = {x - 1, y - 1, x + 1, y + 1};
      return p;
    }
  }
  // Surrounding land: parcels of a jittered 120 m grid, fields / meadows / bare soil.
  const double cell = 120.0;
  const int cx = static_cast<int>(std::floor(x / cell)),
            cy = static_cast<int>(std::floor(y / cell));
  const std::uint32_t h = internal::Hash2(cx, cy, g.seed ^ 0x51ed27u);
  const float r = internal::HashToUnit(h);
  p.material = r < 0.5f ? Material::kField : (r < 0.8f ? Material::kGrass : Material::kSoil);
  p.axis = (h >> 3) & 1;
  p.seed = h;
  p.rect = {cx * cell, cy * cell, (cx + 1) * cell, (cy + 1) * cell};
  return p;
}

// ---------------------------------------------------------------------------------------------
// Generation

namespace {

Vector3f F(double x, double y, double z) {
  return Vector3f(static_cast<float>(x), static_cast<float>(y), static_cast<float>(z));
}

struct Uv {
  Vector3f ua = Vector3f::Zero(), va = Vector3f::Zero();
  float uo = 0, vo = 0;
};

class Builder {
 public:
  Builder(Town* town, std::uint64_t seed) : town_(town), rng_(seed) {}
  Rng& rng() { return rng_; }

  // Triangle with the winding fixed so that its normal points along `outward`.
  void Tri(Vector3f a, Vector3f b, Vector3f c, const Vector3f& outward, Material m,
           std::uint16_t inst, std::uint32_t seed, const Uv& uv) {
    if ((b - a).cross(c - a).dot(outward) < 0) std::swap(b, c);
    SceneTriangle t;
    t.v[0] = a;
    t.v[1] = b;
    t.v[2] = c;
    t.u_axis = uv.ua;
    t.v_axis = uv.va;
    t.u_offset = uv.uo;
    t.v_offset = uv.vo;
    t.material = m;
    t.instance = inst;
    t.object_seed = seed;
    town_->triangles.push_back(t);
  }
  void Quad(const Vector3f& a, const Vector3f& b, const Vector3f& c, const Vector3f& d,
            const Vector3f& outward, Material m, std::uint16_t inst, std::uint32_t seed,
            const Uv& uv) {
    Tri(a, b, c, outward, m, inst, seed, uv);
    Tri(a, c, d, outward, m, inst, seed, uv);
  }

  // Axis-aligned box without bottom face; texture in metres (sides: along-face x height).
  void Box(double x0, double y0, double z0, double x1, double y1, double z1, Material m,
           std::uint16_t inst, std::uint32_t seed, Material top = Material::kCount) {
    if (top == Material::kCount) top = m;
    Uv uv_top;
    uv_top.ua = F(1, 0, 0);
    uv_top.va = F(0, 1, 0);
    Quad(F(x0, y0, z1), F(x1, y0, z1), F(x1, y1, z1), F(x0, y1, z1), F(0, 0, 1), top, inst, seed,
         uv_top);
    Uv ux;  // faces normal to y: u = x
    ux.ua = F(1, 0, 0);
    ux.va = F(0, 0, 1);
    Uv uy;
    uy.ua = F(0, 1, 0);
    uy.va = F(0, 0, 1);
    Quad(F(x0, y0, z0), F(x1, y0, z0), F(x1, y0, z1), F(x0, y0, z1), F(0, -1, 0), m, inst, seed,
         ux);
    Quad(F(x0, y1, z0), F(x1, y1, z0), F(x1, y1, z1), F(x0, y1, z1), F(0, 1, 0), m, inst, seed, ux);
    Quad(F(x0, y0, z0), F(x0, y1, z0), F(x0, y1, z1), F(x0, y0, z1), F(-1, 0, 0), m, inst, seed,
         uy);
    Quad(F(x1, y0, z0), F(x1, y1, z0), F(x1, y1, z1), F(x1, y0, z1), F(1, 0, 0), m, inst, seed, uy);
  }

  // Facade wall along the segment (x0,y0)-(x1,y1) from z = 0 to `height`, outward normal `n`.
  // Texture coordinates are in window cells: u = column (fitted to an integer count), v = storey.
  // Returns the column width.
  double Wall(double x0, double y0, double x1, double y1, double height, double storey_h,
              double column_w, const Vector3f& n, Material m, std::uint16_t inst,
              std::uint32_t seed) {
    const double len = std::hypot(x1 - x0, y1 - y0);
    const int cols = std::max(1, static_cast<int>(std::lround(len / column_w)));
    const double cw = len / cols;
    Uv uv;
    const double ux = (x1 - x0) / len / cw, uy = (y1 - y0) / len / cw;
    uv.ua = F(ux, uy, 0);
    uv.uo = static_cast<float>(-(ux * x0 + uy * y0));
    uv.va = F(0, 0, 1.0 / storey_h);
    Quad(F(x0, y0, 0), F(x1, y1, 0), F(x1, y1, height), F(x0, y0, height), n, m, inst, seed, uv);
    return cw;
  }

  Town* town_;
  Rng rng_;
};

Vector3f Outward(double nx, double ny) { return F(nx, ny, 0); }

struct FacadeStyle {
  Material wall;
  double storey_h;
  double column_w;
};

// Gabled or hipped roof on rectangle r at eave height z0 with pitch `slope` (rise / run).
// ridge_axis: 0 = ridge along x, 1 = along y, -1 = along the longer side.
void Roof(Builder& b, const Rect2& r, double z0, RoofKind kind, double slope, Material m,
          Material wall, std::uint16_t inst, std::uint32_t seed, double storey_h, int ridge_axis) {
  const double w = r.x1 - r.x0, d = r.y1 - r.y0;
  if (kind == RoofKind::kFlat) {
    Uv uv;
    uv.ua = F(1, 0, 0);
    uv.va = F(0, 1, 0);
    b.Quad(F(r.x0, r.y0, z0), F(r.x1, r.y0, z0), F(r.x1, r.y1, z0), F(r.x0, r.y1, z0), F(0, 0, 1),
           m, inst, seed, uv);
    return;
  }
  const bool along_x = ridge_axis < 0 ? w >= d : ridge_axis == 0;  // ridge direction
  const double half = 0.5 * (along_x ? d : w);
  const double rise = half * slope;
  const double zr = z0 + rise;
  const double inset =
      kind == RoofKind::kHipped ? std::min(half, 0.5 * (along_x ? w : d) - 0.01) : 0;
  const double slope_len = std::hypot(half, rise);
  (void)storey_h;
  Uv plain;  // gable triangles: plain wall (v < 0)
  plain.vo = -1;
  if (along_x) {
    const double ym = 0.5 * (r.y0 + r.y1);
    const Vector3f r0 = F(r.x0 + inset, ym, zr), r1 = F(r.x1 - inset, ym, zr);
    // South slope: u = x, v = distance up the slope.
    Uv us;
    us.ua = F(1, 0, 0);
    us.va = F(0, half / slope_len, rise / slope_len);
    us.vo = static_cast<float>(-(half / slope_len * r.y0 + rise / slope_len * z0));
    b.Quad(F(r.x0, r.y0, z0), F(r.x1, r.y0, z0), r1, r0, F(0, -rise, half), m, inst, seed, us);
    Uv un;
    un.ua = F(1, 0, 0);
    un.va = F(0, -half / slope_len, rise / slope_len);
    un.vo = static_cast<float>(-(-half / slope_len * r.y1 + rise / slope_len * z0));
    b.Quad(F(r.x0, r.y1, z0), F(r.x1, r.y1, z0), r1, r0, F(0, rise, half), m, inst, seed, un);
    if (kind == RoofKind::kGabled) {
      b.Tri(F(r.x0, r.y0, z0), F(r.x0, r.y1, z0), r0, F(-1, 0, 0), wall, inst, seed, plain);
      b.Tri(F(r.x1, r.y0, z0), F(r.x1, r.y1, z0), r1, F(1, 0, 0), wall, inst, seed, plain);
    } else {
      Uv uw;
      uw.ua = F(0, 1, 0);
      uw.va = F(half / slope_len, 0, rise / slope_len);
      uw.vo = static_cast<float>(-(half / slope_len * r.x0 + rise / slope_len * z0));
      b.Tri(F(r.x0, r.y0, z0), F(r.x0, r.y1, z0), r0, F(-rise, 0, half), m, inst, seed, uw);
      Uv ue = uw;
      ue.va = F(-half / slope_len, 0, rise / slope_len);
      ue.vo = static_cast<float>(-(-half / slope_len * r.x1 + rise / slope_len * z0));
      b.Tri(F(r.x1, r.y0, z0), F(r.x1, r.y1, z0), r1, F(rise, 0, half), m, inst, seed, ue);
    }
  } else {
    const double xm = 0.5 * (r.x0 + r.x1);
    const Vector3f r0 = F(xm, r.y0 + inset, zr), r1 = F(xm, r.y1 - inset, zr);
    Uv uw;
    uw.ua = F(0, 1, 0);
    uw.va = F(half / slope_len, 0, rise / slope_len);
    uw.vo = static_cast<float>(-(half / slope_len * r.x0 + rise / slope_len * z0));
    b.Quad(F(r.x0, r.y0, z0), F(r.x0, r.y1, z0), r1, r0, F(-rise, 0, half), m, inst, seed, uw);
    Uv ue = uw;
    ue.va = F(-half / slope_len, 0, rise / slope_len);
    ue.vo = static_cast<float>(-(-half / slope_len * r.x1 + rise / slope_len * z0));
    b.Quad(F(r.x1, r.y0, z0), F(r.x1, r.y1, z0), r1, r0, F(rise, 0, half), m, inst, seed, ue);
    if (kind == RoofKind::kGabled) {
      b.Tri(F(r.x0, r.y0, z0), F(r.x1, r.y0, z0), r0, F(0, -1, 0), wall, inst, seed, plain);
      b.Tri(F(r.x0, r.y1, z0), F(r.x1, r.y1, z0), r1, F(0, 1, 0), wall, inst, seed, plain);
    } else {
      Uv us;
      us.ua = F(1, 0, 0);
      us.va = F(0, half / slope_len, rise / slope_len);
      us.vo = static_cast<float>(-(half / slope_len * r.y0 + rise / slope_len * z0));
      b.Tri(F(r.x0, r.y0, z0), F(r.x1, r.y0, z0), r0, F(0, -rise, half), m, inst, seed, us);
      Uv un = us;
      un.va = F(0, -half / slope_len, rise / slope_len);
      un.vo = static_cast<float>(-(-half / slope_len * r.y1 + rise / slope_len * z0));
      b.Tri(F(r.x0, r.y1, z0), F(r.x1, r.y1, z0), r1, F(0, rise, half), m, inst, seed, un);
    }
  }
}

// Emits a building from its footprint rectangles; returns its record (id assigned by caller).
void EmitBuilding(Builder& b, Building* bd, const FacadeStyle& style, Material roof_m,
                  bool balconies, double roof_slope, int ridge_axis = -1) {
  const std::uint16_t inst = bd->id;
  const std::uint32_t seed = b.rng().Seed32();
  Rng& rng = b.rng();
  bd->bounds_min = Eigen::Vector3d(1e9, 1e9, 0);
  bd->bounds_max = Eigen::Vector3d(-1e9, -1e9, 0);
  double top = bd->eave_height_m;
  for (const Rect2& r : bd->footprint) {
    const double h = bd->eave_height_m;
    b.Wall(r.x0, r.y0, r.x1, r.y0, h, style.storey_h, style.column_w, Outward(0, -1), style.wall,
           inst, seed);
    b.Wall(r.x1, r.y1, r.x0, r.y1, h, style.storey_h, style.column_w, Outward(0, 1), style.wall,
           inst, seed);
    b.Wall(r.x0, r.y1, r.x0, r.y0, h, style.storey_h, style.column_w, Outward(-1, 0), style.wall,
           inst, seed);
    b.Wall(r.x1, r.y0, r.x1, r.y1, h, style.storey_h, style.column_w, Outward(1, 0), style.wall,
           inst, seed);
    Roof(b, r, h, bd->roof, roof_slope, roof_m, style.wall, inst, seed, style.storey_h, ridge_axis);
    if (bd->roof != RoofKind::kFlat) {
      const bool along_x = ridge_axis < 0 ? r.x1 - r.x0 >= r.y1 - r.y0 : ridge_axis == 0;
      const double half = 0.5 * (along_x ? r.y1 - r.y0 : r.x1 - r.x0);
      top = std::max(top, h + half * roof_slope);
    } else if (bd->kind == BuildingKind::kBlock) {
      // Roof furniture: a stair house / HVAC boxes.
      const int n = rng.UniformInt(0, 2);
      for (int k = 0; k < n; ++k) {
        const double sx = rng.Uniform(2, 5), sy = rng.Uniform(2, 5), sz = rng.Uniform(1.2, 3);
        if (r.x1 - r.x0 < sx + 2 || r.y1 - r.y0 < sy + 2) continue;
        const double x0 = rng.Uniform(r.x0 + 1, r.x1 - 1 - sx),
                     y0 = rng.Uniform(r.y0 + 1, r.y1 - 1 - sy);
        b.Box(x0, y0, h - 0.1, x0 + sx, y0 + sy, h + sz, Material::kRoofMetal, inst, seed ^ k);
        top = std::max(top, h + sz);
      }
    }
    if (balconies && bd->storeys >= 3) {
      // Balconies on the south and north walls, every other window column from storey 1 up.
      for (int side = 0; side < 2; ++side) {
        const double y = side == 0 ? r.y0 : r.y1;
        const double dir = side == 0 ? -1 : 1;
        const double len = r.x1 - r.x0;
        const int cols = std::max(1, static_cast<int>(std::lround(len / style.column_w)));
        const double cw = len / cols;
        for (int c = 1; c + 1 < cols; c += 2) {
          for (int s = 1; s < bd->storeys; ++s) {
            const double z0 = s * style.storey_h - 0.15;
            const double x0 = r.x0 + c * cw + 0.1, x1 = r.x0 + (c + 1) * cw - 0.1;
            const double yo = y + dir * 1.3;
            b.Box(x0, std::min(y, yo), z0, x1, std::max(y, yo), z0 + 1.1, Material::kBalcony, inst,
                  seed);
          }
        }
      }
    }
    bd->bounds_min.x() = std::min(bd->bounds_min.x(), r.x0 - (balconies ? 1.3 : 0));
    bd->bounds_min.y() = std::min(bd->bounds_min.y(), r.y0 - (balconies ? 1.3 : 0));
    bd->bounds_max.x() = std::max(bd->bounds_max.x(), r.x1 + (balconies ? 1.3 : 0));
    bd->bounds_max.y() = std::max(bd->bounds_max.y(), r.y1 + (balconies ? 1.3 : 0));
  }
  bd->top_height_m = top;
  bd->bounds_max.z() = top;
}

void Tree(Builder& b, double x, double y, double crown_r, double trunk_h) {
  Rng& rng = b.rng();
  const std::uint32_t seed = rng.Seed32();
  const double tw = 0.18 + 0.05 * crown_r;
  Uv none;
  b.Box(x - tw, y - tw, 0, x + tw, y + tw, trunk_h + crown_r * 0.5, Material::kTrunk, 0, seed);
  // Jittered icosahedron crown.
  static const double kPhi = 1.618033988749895;
  static const double kIco[12][3] = {{-1, kPhi, 0}, {1, kPhi, 0}, {-1, -kPhi, 0}, {1, -kPhi, 0},
                                     {0, -1, kPhi}, {0, 1, kPhi}, {0, -1, -kPhi}, {0, 1, -kPhi},
                                     {kPhi, 0, -1}, {kPhi, 0, 1}, {-kPhi, 0, -1}, {-kPhi, 0, 1}};
  static const int kFaces[20][3] = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                                    {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                                    {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                                    {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  const double cz = trunk_h + crown_r;
  const double vert = rng.Uniform(0.8, 1.3);
  Vector3f p[12];
  for (int i = 0; i < 12; ++i) {
    const double s = crown_r * rng.Uniform(0.8, 1.15) / std::sqrt(1 + kPhi * kPhi);
    p[i] = F(x + kIco[i][0] * s, y + kIco[i][1] * s, cz + kIco[i][2] * s * vert);
  }
  const Vector3f c = F(x, y, cz);
  for (const auto& f : kFaces) {
    const Vector3f out = (p[f[0]] + p[f[1]] + p[f[2]]) / 3.0f - c;
    b.Tri(p[f[0]], p[f[1]], p[f[2]], out, Material::kTreeCrown, 0, seed, none);
  }
}

void Car(Builder& b, double x, double y, bool along_x) {
  Rng& rng = b.rng();
  const std::uint32_t seed = rng.Seed32();
  const double l = rng.Uniform(3.8, 4.8), w = rng.Uniform(1.7, 1.9);
  const double hx = along_x ? l / 2 : w / 2, hy = along_x ? w / 2 : l / 2;
  b.Box(x - hx, y - hy, 0.2, x + hx, y + hy, 0.85, Material::kCar, 0, seed);
  const double cx = along_x ? hx * 0.5 : hx * 0.9, cy = along_x ? hy * 0.9 : hy * 0.5;
  const double off = rng.Uniform(-0.2, 0.1) * l;
  const double ox = along_x ? off : 0, oy = along_x ? 0 : off;
  b.Box(x + ox - cx, y + oy - cy, 0.85, x + ox + cx, y + oy + cy, rng.Uniform(1.3, 1.5),
        Material::kCarGlass, 0, seed, Material::kCar);
}

Material RandomWall(Rng& rng, bool house) {
  const double r = rng.Uniform();
  if (house) return r < 0.55 ? Material::kWallPlaster : Material::kWallBrick;
  if (r < 0.4) return Material::kWallConcrete;
  if (r < 0.65) return Material::kWallPlaster;
  if (r < 0.85) return Material::kWallBrick;
  return Material::kWallGlass;
}

struct BlockContext {
  Rect2 area;  // usable interior of the block (inside the sidewalks)
  int index = 0;
  std::vector<GroundPatch>* patches;
};

class TownGenerator {
 public:
  TownGenerator(const TownOptions& o, std::uint64_t seed, Town* town)
      : o_(o), town_(town), b_(town, seed) {}

  void Run() {
    Rng& rng = b_.rng();
    GroundLayout& g = town_->ground;
    g.seed = rng.Seed32();
    g.extent_m = o_.ground_extent_m;
    g.road_width_m = rng.Uniform(8, 12);
    g.sidewalk_m = rng.Uniform(2, 3.5);
    const double half = 0.5 * o_.size_m;
    for (int axis = 0; axis < 2; ++axis) {
      std::vector<double>& v = axis == 0 ? g.road_x : g.road_y;
      double x = -half;
      v.push_back(x);
      while (x < half - 40) {
        x += rng.Uniform(65, 115);
        v.push_back(std::min(x, half + 40));
      }
    }
    g.town = {g.road_x.front(), g.road_y.front(), g.road_x.back(), g.road_y.back()};
    const int bxn = static_cast<int>(g.road_x.size()) - 1,
              byn = static_cast<int>(g.road_y.size()) - 1;
    const double m = 0.5 * g.road_width_m + g.sidewalk_m;
    std::vector<std::vector<GroundPatch>> block_patches(bxn * byn);
    for (int by = 0; by < byn; ++by) {
      for (int bx = 0; bx < bxn; ++bx) {
        BlockContext ctx;
        ctx.index = bx + by * bxn;
        ctx.area = {g.road_x[bx] + m, g.road_y[by] + m, g.road_x[bx + 1] - m, g.road_y[by + 1] - m};
        ctx.patches = &block_patches[ctx.index];
        Block(ctx);
      }
    }
    g.block_first_patch.push_back(0);
    for (auto& bp : block_patches) {
      g.patches.insert(g.patches.end(), bp.begin(), bp.end());
      g.block_first_patch.push_back(static_cast<int>(g.patches.size()));
    }
    Roads();
    Outskirts();
  }

 private:
  void Patch(BlockContext& c, const Rect2& r, Material m, int axis = 0) {
    GroundPatch p;
    p.rect = r;
    p.material = m;
    p.axis = axis;
    p.seed = b_.rng().Seed32();
    c.patches->push_back(p);
  }

  Building& NewBuilding(BuildingKind kind) {
    SKYSWEEP_REQUIRE_FIELD(town_->buildings.size() < 65535, "town.size_m")
        << "= " << o_.size_m << " makes too many buildings (> 65535): reduce it";
    town_->buildings.emplace_back();
    Building& bd = town_->buildings.back();
    bd.id = static_cast<std::uint16_t>(town_->buildings.size());
    bd.kind = kind;
    return bd;
  }

  void Block(BlockContext& c) {
    Rng& rng = b_.rng();
    const double w = c.area.x1 - c.area.x0, d = c.area.y1 - c.area.y0;
    if (w < 12 || d < 12) {
      Patch(c, c.area, Material::kPaving);
      return;
    }
    if (rng.Bernoulli(o_.density)) {
      const double r = rng.Uniform();
      if (r < 0.4)
        Detached(c);
      else if (r < 0.65)
        Terraces(c);
      else
        Apartments(c);
    } else {
      const double r = rng.Uniform();
      if (r < 0.3)
        Park(c);
      else if (r < 0.6)
        Fields(c);
      else if (r < 0.85)
        Parking(c, c.area);
      else {
        Patch(c, c.area, Material::kSoil);
      }
    }
  }

  void Trees(const Rect2& r, double density_per_100m2) {
    Rng& rng = b_.rng();
    const double area = (r.x1 - r.x0) * (r.y1 - r.y0);
    const int n =
        static_cast<int>(area / 100.0 * density_per_100m2 * o_.vegetation / 0.35 + rng.Uniform());
    for (int k = 0; k < n; ++k) {
      const double cr = rng.Uniform(1.5, 4.0);
      if (r.x1 - r.x0 < 2 * cr || r.y1 - r.y0 < 2 * cr) continue;
      Tree(b_, rng.Uniform(r.x0 + cr, r.x1 - cr), rng.Uniform(r.y0 + cr, r.y1 - cr), cr,
           rng.Uniform(1.5, 4.0));
    }
  }

  void Hedge(double x0, double y0, double x1, double y1) {
    Rng& rng = b_.rng();
    const double h = rng.Uniform(0.9, 2.0), t = rng.Uniform(0.35, 0.6);
    const std::uint32_t seed = rng.Seed32();
    if (std::abs(x1 - x0) > std::abs(y1 - y0))
      b_.Box(std::min(x0, x1), y0 - t, 0, std::max(x0, x1), y0 + t, h, Material::kHedge, 0, seed);
    else
      b_.Box(x0 - t, std::min(y0, y1), 0, x0 + t, std::max(y0, y1), h, Material::kHedge, 0, seed);
  }

  void Detached(BlockContext& c) {
    Rng& rng = b_.rng();
    Patch(c, c.area, Material::kGrass);
    const double w = c.area.x1 - c.area.x0, d = c.area.y1 - c.area.y0;
    const int nx = std::max(1, static_cast<int>(w / rng.Uniform(17, 26)));
    const int ny = std::max(1, static_cast<int>(d / rng.Uniform(20, 30)));
    const double lw = w / nx, ld = d / ny;
    for (int j = 0; j < ny; ++j) {
      for (int i = 0; i < nx; ++i) {
        const Rect2 lot = {c.area.x0 + i * lw, c.area.y0 + j * ld, c.area.x0 + (i + 1) * lw,
                           c.area.y0 + (j + 1) * ld};
        if (rng.Bernoulli(0.08)) {  // empty lot
          if (rng.Bernoulli(0.5)) Patch(c, lot, Material::kSoil);
          Trees(lot, 0.8);
          continue;
        }
        Building& bd = NewBuilding(BuildingKind::kDetached);
        const double hw = std::min(lw - 6, rng.Uniform(7.5, 13)),
                     hd = std::min(ld - 8, rng.Uniform(8, 12));
        if (hw < 4 || hd < 4) {
          town_->buildings.pop_back();
          continue;
        }
        const double x0 = lot.x0 + rng.Uniform(2.5, std::max(2.6, lw - hw - 2.5));
        const double y0 = lot.y0 + rng.Uniform(3.0, std::max(3.1, ld - hd - 3.0));
        bd.footprint.push_back({x0, y0, x0 + hw, y0 + hd});
        if (rng.Bernoulli(0.35)) {  // L-shaped
          const double ew = hw * rng.Uniform(0.35, 0.5), ed = rng.Uniform(3, 5);
          const double ey = j % 2 == 0 ? y0 + hd : y0 - ed;
          if (ey > lot.y0 + 1 && ey + ed < lot.y1 - 1)
            bd.footprint.push_back({x0, ey, x0 + ew, ey + ed});
        }
        bd.storeys = rng.UniformInt(1, 3);
        const double sh = rng.Uniform(2.7, 3.1);
        bd.eave_height_m = bd.storeys * sh + 0.3;
        const double rr = rng.Uniform();
        bd.roof = rr < 0.55 ? RoofKind::kGabled : (rr < 0.85 ? RoofKind::kHipped : RoofKind::kFlat);
        FacadeStyle style{RandomWall(rng, true), sh, rng.Uniform(2.4, 3.4)};
        const Material roof_m = bd.roof == RoofKind::kFlat ? Material::kRoofGravel
                                : rng.Bernoulli(0.8)       ? Material::kRoofTiles
                                                           : Material::kRoofMetal;
        EmitBuilding(b_, &bd, style, roof_m, false, rng.Uniform(0.5, 0.9));
        // Driveway + car, garden trees, hedges on the street side.
        const double dx = x0 + hw + 0.5;
        if (dx + 3 < lot.x1) {
          const double dy0 = j % 2 == 0 ? lot.y0 : y0, dy1 = j % 2 == 0 ? y0 + 5 : lot.y1;
          Patch(c, {dx, dy0, std::min(dx + 3.2, lot.x1), dy1}, Material::kPaving, 1);
          if (rng.Bernoulli(0.5) && dy1 - dy0 > 6) Car(b_, dx + 1.6, 0.5 * (dy0 + dy1), false);
        }
        const Rect2 garden = j % 2 == 0 ? Rect2{lot.x0, y0 + hd + 1, lot.x1, lot.y1}
                                        : Rect2{lot.x0, lot.y0, lot.x1, y0 - 1};
        if (garden.y1 - garden.y0 > 3) Trees(garden, 0.7);
        if (rng.Bernoulli(0.5 * o_.vegetation / 0.35)) {
          const double hy = j % 2 == 0 ? lot.y0 + 0.6 : lot.y1 - 0.6;
          Hedge(lot.x0 + 0.5, hy, std::max(lot.x0 + 1.0, dx - 0.5), hy);
        }
        if (rng.Bernoulli(0.3 * o_.vegetation / 0.35))
          Hedge(lot.x1 - 0.5, lot.y0 + 1, lot.x1 - 0.5, lot.y1 - 1);
      }
    }
  }

  void Terraces(BlockContext& c) {
    Rng& rng = b_.rng();
    Patch(c, c.area, Material::kGrass);
    const double w = c.area.x1 - c.area.x0, d = c.area.y1 - c.area.y0;
    const double depth = rng.Uniform(9, 12);
    const double front = rng.Uniform(2, 5);
    const int storeys_base = rng.UniformInt(2, 3);
    const RoofKind roof = rng.Bernoulli(0.8) ? RoofKind::kGabled : RoofKind::kFlat;
    const double slope = rng.Uniform(0.6, 1.0);
    const Material wall_base = RandomWall(rng, true);
    // Ridges parallel to the street (eaves to the street) or gables to the street.
    const int ridge_axis = rng.Bernoulli(0.6) ? 0 : 1;
    for (int side = 0; side < 2; ++side) {
      if (side == 1 && d < 2 * (depth + front) + 6) break;
      const double y0 = side == 0 ? c.area.y0 + front : c.area.y1 - front - depth;
      double x = c.area.x0 + rng.Uniform(1, 4);
      while (x < c.area.x1 - 8) {
        const double hw = std::min(c.area.x1 - 2 - x, rng.Uniform(5.5, 8.0));
        if (hw < 4.5) break;
        Building& bd = NewBuilding(BuildingKind::kTerrace);
        bd.footprint.push_back({x, y0, x + hw, y0 + depth});
        bd.storeys = storeys_base + (rng.Bernoulli(0.2) ? 1 : 0);
        const double sh = 2.9;
        bd.eave_height_m = bd.storeys * sh + 0.2 + rng.Uniform(-0.2, 0.4);
        bd.roof = roof;
        FacadeStyle style{rng.Bernoulli(0.7) ? wall_base : RandomWall(rng, true), sh, hw / 2};
        EmitBuilding(b_, &bd, style,
                     roof == RoofKind::kFlat ? Material::kRoofGravel : Material::kRoofTiles, false,
                     ridge_axis == 0 ? slope * 0.8 : slope, ridge_axis);
        x += hw;
      }
      if (rng.Bernoulli(0.6) && w > 20) {
        const double cy = side == 0 ? c.area.y0 + front * 0.5 : c.area.y1 - front * 0.5;
        for (double cx = c.area.x0 + 4; cx < c.area.x1 - 4; cx += rng.Uniform(6, 14))
          if (rng.Bernoulli(0.4)) Car(b_, cx, cy, true);
      }
    }
    // Back gardens with trees and a hedge between them.
    const Rect2 gardens = {c.area.x0, c.area.y0 + front + depth + 1, c.area.x1,
                           c.area.y1 - front - depth - 1};
    if (gardens.y1 - gardens.y0 > 4) {
      Trees(gardens, 0.5);
      if (rng.Bernoulli(0.6)) {
        const double ym = 0.5 * (gardens.y0 + gardens.y1);
        Hedge(gardens.x0 + 1, ym, gardens.x1 - 1, ym);
      }
    }
  }

  void Apartments(BlockContext& c) {
    Rng& rng = b_.rng();
    Patch(c, c.area, rng.Bernoulli(0.6) ? Material::kPaving : Material::kGrass);
    const double w = c.area.x1 - c.area.x0, d = c.area.y1 - c.area.y0;
    // 1 or 2 parcels along the longer side.
    const int parcels = (std::max(w, d) > 70 && rng.Bernoulli(0.6)) ? 2 : 1;
    for (int p = 0; p < parcels; ++p) {
      Rect2 a = c.area;
      if (parcels == 2) {
        if (w >= d) {
          a.x0 = c.area.x0 + p * w / 2;
          a.x1 = a.x0 + w / 2;
        } else {
          a.y0 = c.area.y0 + p * d / 2;
          a.y1 = a.y0 + d / 2;
        }
      }
      const double s = rng.Uniform(2, 6);
      Rect2 r = {a.x0 + s, a.y0 + s, a.x1 - s, a.y1 - s};
      const double rw = r.x1 - r.x0, rd = r.y1 - r.y0;
      if (rw < 10 || rd < 10) continue;
      Building& bd = NewBuilding(BuildingKind::kBlock);
      const double wing = rng.Uniform(10, 15);
      const double shape = rng.Uniform();
      if (shape < 0.3 || rw < 2 * wing + 8 || rd < 2 * wing + 8) {
        // Rectangle (a slab of limited depth).
        if (rd > rw) {
          const double sw = std::min(rw, rng.Uniform(12, 20));
          bd.footprint.push_back({r.x0, r.y0, r.x0 + sw, r.y1});
        } else {
          const double sd = std::min(rd, rng.Uniform(12, 20));
          bd.footprint.push_back({r.x0, r.y0, r.x1, r.y0 + sd});
        }
      } else if (shape < 0.55) {  // L
        bd.footprint.push_back({r.x0, r.y0, r.x1, r.y0 + wing});
        bd.footprint.push_back({r.x0, r.y0 + wing, r.x0 + wing, r.y1});
      } else if (shape < 0.8) {  // U
        bd.footprint.push_back({r.x0, r.y0, r.x1, r.y0 + wing});
        bd.footprint.push_back({r.x0, r.y0 + wing, r.x0 + wing, r.y1});
        bd.footprint.push_back({r.x1 - wing, r.y0 + wing, r.x1, r.y1});
      } else {  // courtyard
        bd.footprint.push_back({r.x0, r.y0, r.x1, r.y0 + wing});
        bd.footprint.push_back({r.x0, r.y1 - wing, r.x1, r.y1});
        bd.footprint.push_back({r.x0, r.y0 + wing, r.x0 + wing, r.y1 - wing});
        bd.footprint.push_back({r.x1 - wing, r.y0 + wing, r.x1, r.y1 - wing});
        const Rect2 yard = {r.x0 + wing, r.y0 + wing, r.x1 - wing, r.y1 - wing};
        Patch(c, yard, rng.Bernoulli(0.5) ? Material::kGrass : Material::kPaving);
        Trees(yard, 0.6);
      }
      bd.storeys = rng.UniformInt(o_.min_storeys, o_.max_storeys);
      const double sh = rng.Uniform(2.9, 3.4);
      bd.eave_height_m = bd.storeys * sh + 0.5;
      bd.roof = bd.storeys <= 5 && rng.Bernoulli(0.3) ? RoofKind::kHipped : RoofKind::kFlat;
      FacadeStyle style{RandomWall(rng, false), sh, rng.Uniform(2.6, 3.8)};
      const Material roof_m = bd.roof != RoofKind::kFlat ? Material::kRoofTiles
                              : rng.Bernoulli(0.7)       ? Material::kRoofGravel
                                                         : Material::kRoofMetal;
      EmitBuilding(b_, &bd, style, roof_m, bd.footprint.size() <= 2 && rng.Bernoulli(0.4),
                   rng.Uniform(0.4, 0.6));
      // Parking strip and street trees around the parcel.
      if (rng.Bernoulli(0.4) && r.y1 < a.y1 - 1) {
        Parking(c, {r.x0, std::max(r.y1 - 0.0, a.y1 - s), r.x1, a.y1});
      }
      if (rng.Bernoulli(o_.vegetation * 1.5)) {
        for (double tx = a.x0 + 3; tx < a.x1 - 3; tx += rng.Uniform(7, 12))
          Tree(b_, tx, a.y0 + std::min(1.5, s * 0.5), rng.Uniform(1.5, 3), rng.Uniform(2, 4));
      }
    }
  }

  void Park(BlockContext& c) {
    Patch(c, c.area, Material::kGrass);
    Rng& rng = b_.rng();
    // Paths.
    const double xm = rng.Uniform(c.area.x0 + 5, c.area.x1 - 5);
    Patch(c, {xm - 1.5, c.area.y0, xm + 1.5, c.area.y1}, Material::kPaving, 1);
    Trees(c.area, 1.2);
  }

  void Fields(BlockContext& c) {
    Rng& rng = b_.rng();
    const double w = c.area.x1 - c.area.x0;
    const double split = rng.Uniform(0.3, 0.7) * w;
    Patch(c, {c.area.x0, c.area.y0, c.area.x0 + split, c.area.y1}, Material::kField,
          rng.UniformInt(0, 1));
    Patch(c, {c.area.x0 + split, c.area.y0, c.area.x1, c.area.y1},
          rng.Bernoulli(0.5) ? Material::kSoil : Material::kField, rng.UniformInt(0, 1));
    if (rng.Bernoulli(0.5))
      Hedge(c.area.x0 + split, c.area.y0 + 1, c.area.x0 + split, c.area.y1 - 1);
  }

  void Parking(BlockContext& c, const Rect2& r) {
    Rng& rng = b_.rng();
    const bool along_x = (r.x1 - r.x0) >= (r.y1 - r.y0);
    Patch(c, r, Material::kParking, along_x ? 0 : 1);
    // Bays: 2.5 m wide, 5 m deep rows, marking lines every 2.5 m (texture), cars in some bays.
    const double fill = rng.Uniform(0.2, 0.8);
    if (along_x) {
      for (double y = r.y0 + 0.5; y + 5 <= r.y1 - 0.5; y += 5) {
        const double off = std::fmod(r.x0, 2.5);
        for (double x = r.x0 - off + 2.5; x + 2.5 <= r.x1; x += 2.5)
          if (rng.Bernoulli(fill)) Car(b_, x + 1.25, y + 2.5, false);
        y += (std::fmod(std::floor((y - r.y0) / 5.0), 2.0) == 1.0) ? 6.0 : 0.0;  // aisles
      }
    } else {
      for (double x = r.x0 + 0.5; x + 5 <= r.x1 - 0.5; x += 5) {
        const double off = std::fmod(r.y0, 2.5);
        for (double y = r.y0 - off + 2.5; y + 2.5 <= r.y1; y += 2.5)
          if (rng.Bernoulli(fill)) Car(b_, x + 2.5, y + 1.25, true);
        x += (std::fmod(std::floor((x - r.x0) / 5.0), 2.0) == 1.0) ? 6.0 : 0.0;
      }
    }
  }

  void Roads() {
    Rng& rng = b_.rng();
    const GroundLayout& g = town_->ground;
    const double p100 = o_.cars_per_100m / 100.0;
    const double hr = 0.5 * g.road_width_m;
    for (int axis = 0; axis < 2; ++axis) {
      const std::vector<double>& lines = axis == 0 ? g.road_x : g.road_y;
      const std::vector<double>& cross = axis == 0 ? g.road_y : g.road_x;
      for (double c : lines) {
        const double len = cross.back() - cross.front();
        const int n = static_cast<int>(len * p100 + rng.Uniform());
        for (int k = 0; k < n; ++k) {
          double t = rng.Uniform(cross.front(), cross.back());
          // Not inside junctions.
          const int j = Bracket(cross, t);
          if (j >= 0 && j + 1 < static_cast<int>(cross.size()) &&
              (t - cross[j] < hr + 3 || cross[j + 1] - t < hr + 3))
            continue;
          const double lane = (rng.Bernoulli(0.5) ? 1 : -1) * hr * rng.Uniform(0.35, 0.7);
          if (axis == 0)
            Car(b_, c + lane, t, false);
          else
            Car(b_, t, c + lane, true);
        }
      }
    }
  }

  void Outskirts() {
    // Woods and tree lines around the town (a ring 40-160 m wide), sparse.
    Rng& rng = b_.rng();
    const Rect2& t = town_->ground.town;
    const double m = 0.5 * town_->ground.road_width_m + town_->ground.sidewalk_m;
    const int n = static_cast<int>(120 * o_.vegetation / 0.35 * (t.x1 - t.x0) / 480.0);
    for (int k = 0; k < n; ++k) {
      const double side = rng.Uniform(), off = rng.Uniform(m + 3, m + 100);
      double x, y;
      if (side < 0.25) {
        x = rng.Uniform(t.x0, t.x1);
        y = t.y0 - off;
      } else if (side < 0.5) {
        x = rng.Uniform(t.x0, t.x1);
        y = t.y1 + off;
      } else if (side < 0.75) {
        x = t.x0 - off;
        y = rng.Uniform(t.y0, t.y1);
      } else {
        x = t.x1 + off;
        y = rng.Uniform(t.y0, t.y1);
      }
      Tree(b_, x, y, rng.Uniform(2, 4.5), rng.Uniform(2, 5));
    }
  }

  TownOptions o_;
  Town* town_;
  Builder b_;
};

}  // namespace

Town GenerateTown(const TownOptions& options, std::uint64_t seed) {
  ThrowIfInvalid(options.Validate().Prefixed("town"));
  Town town;
  town.seed = seed;
  town.options = options;
  TownGenerator gen(options, seed, &town);
  gen.Run();
  return town;
}

}  // namespace skysweep::synth
