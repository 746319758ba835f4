// Two-epoch towns: the edit (demolish, raise / lower, add), the city-model writers (OBJ, CityGML)
// and the ground truth file.
#include "skysweep/synth/town_changes.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <iomanip>
#include <nlohmann/json.hpp>
#include <sstream>

#include "random.h"
#include "skysweep/core/error.h"
#include "skysweep/core/json_checked.h"
#include "skysweep/io/image_io.h"

namespace skysweep::synth {

using internal::Rng;
using nlohmann::json;
using ::skysweep::internal::JsonValue;
using ::skysweep::internal::RejectUnknownKeys;

FieldError TownChangeOptions::Validate() const {
  if (!(demolished_share >= 0 && demolished_share <= 1)) {
    return InvalidField("demolished_share") << "= " << demolished_share << " must be in [0, 1]";
  }
  if (!(height_changed_share >= 0 && height_changed_share <= 1 - demolished_share)) {
    return InvalidField("height_changed_share")
           << "= " << height_changed_share << " must be in [0, " << 1 - demolished_share
           << "] (at most 1 - demolished_share)";
  }
  if (!(min_abs_dh_m > 0 && min_abs_dh_m <= 50)) {
    return InvalidField("min_abs_dh_m") << "= " << min_abs_dh_m << " must be in (0, 50]";
  }
  if (!(max_abs_dh_m >= min_abs_dh_m && max_abs_dh_m <= 50)) {
    return InvalidField("max_abs_dh_m") << "= " << max_abs_dh_m << " must be in [" << min_abs_dh_m
                                        << ", 50] (not below min_abs_dh_m)";
  }
  if (new_buildings < 0 || new_buildings > 100) {
    return InvalidField("new_buildings") << "= " << new_buildings << " must be in [0, 100]";
  }
  if (!(registration_error_m >= 0 && registration_error_m < 1000)) {
    return InvalidField("registration_error_m")
           << "= " << registration_error_m << " must be in [0, 1000)";
  }
  if (!(registration_error_deg >= 0 && registration_error_deg < 90)) {
    return InvalidField("registration_error_deg")
           << "= " << registration_error_deg << " must be in [0, 90)";
  }
  if (!origin.allFinite()) return {"origin", "must be finite"};
  return {};
}

void to_json(json& j, const TownChangeOptions& o) {
  j = json{{"demolished_share", o.demolished_share},
           {"height_changed_share", o.height_changed_share},
           {"min_abs_dh_m", o.min_abs_dh_m},
           {"max_abs_dh_m", o.max_abs_dh_m},
           {"new_buildings", o.new_buildings},
           {"lod1", o.lod1},
           {"registration_error_m", o.registration_error_m},
           {"registration_error_deg", o.registration_error_deg},
           {"origin", {o.origin.x(), o.origin.y(), o.origin.z()}}};
}

void from_json(const json& j, TownChangeOptions& o) {
  TownChangeOptions d;
  RejectUnknownKeys(j, json(d), "changes option");
  o.demolished_share = JsonValue(j, "demolished_share", d.demolished_share);
  o.height_changed_share = JsonValue(j, "height_changed_share", d.height_changed_share);
  o.min_abs_dh_m = JsonValue(j, "min_abs_dh_m", d.min_abs_dh_m);
  o.max_abs_dh_m = JsonValue(j, "max_abs_dh_m", d.max_abs_dh_m);
  o.new_buildings = JsonValue(j, "new_buildings", d.new_buildings);
  o.lod1 = JsonValue(j, "lod1", d.lod1);
  o.registration_error_m = JsonValue(j, "registration_error_m", d.registration_error_m);
  o.registration_error_deg = JsonValue(j, "registration_error_deg", d.registration_error_deg);
  const auto origin =
      JsonValue(j, "origin", std::vector<double>{d.origin.x(), d.origin.y(), d.origin.z()});
  SKYSWEEP_REQUIRE_FIELD(origin.size() == 3, "changes.origin") << "must have 3 numbers";
  o.origin = Eigen::Vector3d(origin[0], origin[1], origin[2]);
}

// ---------------------------------------------------------------------------------------------
// The edit

namespace {

using V3f = Eigen::Vector3f;

std::string ModelId(int instance) { return "b" + std::to_string(instance); }

void AddTri(Town* town, V3f a, V3f b, V3f c, const V3f& outward, Material m, std::uint16_t inst,
            const V3f& u_axis, const V3f& v_axis, std::uint32_t seed) {
  if ((b - a).cross(c - a).dot(outward) < 0) std::swap(b, c);
  SceneTriangle t;
  t.v[0] = a;
  t.v[1] = b;
  t.v[2] = c;
  t.u_axis = u_axis;
  t.v_axis = v_axis;
  t.material = m;
  t.instance = inst;
  t.object_seed = seed;
  town->triangles.push_back(t);
}

// A flat-roofed box building [x0, x1] x [y0, y1] x [0, h] (no bottom face).
void AddBoxBuilding(Town* town, const Rect2& r, double h, std::uint16_t inst, std::uint32_t seed) {
  const float x0 = static_cast<float>(r.x0), x1 = static_cast<float>(r.x1);
  const float y0 = static_cast<float>(r.y0), y1 = static_cast<float>(r.y1);
  const float z = static_cast<float>(h);
  auto quad = [&](V3f a, V3f b, V3f c, V3f d, V3f n, Material m, V3f ua, V3f va) {
    AddTri(town, a, b, c, n, m, inst, ua, va, seed);
    AddTri(town, a, c, d, n, m, inst, ua, va, seed);
  };
  const V3f ex(1, 0, 0), ey(0, 1, 0), ez(0, 0, 1);
  const float cell = 1.0f / 3.0f;  // facade texture: window cells of 3 m
  quad({x0, y0, z}, {x1, y0, z}, {x1, y1, z}, {x0, y1, z}, ez, Material::kRoofGravel, ex, ey);
  quad({x0, y0, 0}, {x1, y0, 0}, {x1, y0, z}, {x0, y0, z}, -ey, Material::kWallConcrete, ex * cell,
       ez * cell);
  quad({x0, y1, 0}, {x1, y1, 0}, {x1, y1, z}, {x0, y1, z}, ey, Material::kWallConcrete, ex * cell,
       ez * cell);
  quad({x0, y0, 0}, {x0, y1, 0}, {x0, y1, z}, {x0, y0, z}, -ex, Material::kWallConcrete, ey * cell,
       ez * cell);
  quad({x1, y0, 0}, {x1, y1, 0}, {x1, y1, z}, {x1, y0, z}, ex, Material::kWallConcrete, ey * cell,
       ez * cell);
  Building b;
  b.id = inst;
  b.kind = BuildingKind::kBlock;
  b.roof = RoofKind::kFlat;
  b.footprint = {r};
  b.storeys = std::max(1, static_cast<int>(h / 3));
  b.eave_height_m = b.top_height_m = h;
  b.bounds_min = Eigen::Vector3d(r.x0, r.y0, 0);
  b.bounds_max = Eigen::Vector3d(r.x1, r.y1, h);
  town->buildings.push_back(b);
}

// Moves every roof point (z >= eave) of the building by dh and stretches its walls below.
void ChangeHeight(Town* town, Building* b, double dh) {
  const double eave = b->eave_height_m;
  const double stretch = (eave + dh) / eave;
  for (SceneTriangle& t : town->triangles) {
    if (t.instance != b->id) continue;
    for (V3f& v : t.v) {
      if (v.z() >= eave - 1e-3)
        v.z() += static_cast<float>(dh);
      else
        v.z() *= static_cast<float>(stretch);
    }
  }
  b->eave_height_m += dh;
  b->top_height_m += dh;
  b->bounds_max.z() += dh;
}

// Whether a camera sees (x, y, z) inside its image.
bool SeenBy(const std::vector<Camera>& cameras, const Eigen::Vector3d& X) {
  for (const Camera& c : cameras) {
    const auto p = c.Project(X);
    if (p && c.InImage(*p)) return true;
  }
  return false;
}

bool Overlaps(const Rect2& a, const Rect2& b, double margin) {
  return a.x0 - margin < b.x1 && b.x0 - margin < a.x1 && a.y0 - margin < b.y1 &&
         b.y0 - margin < a.y1;
}

// The buildings whose roof centre a camera sees (indices into town.buildings), in a seeded order.
std::vector<int> SeenBuildingsShuffled(const Town& town, const std::vector<Camera>& cameras,
                                       Rng* rng) {
  std::vector<int> seen;
  for (std::size_t i = 0; i < town.buildings.size(); ++i) {
    const Building& b = town.buildings[i];
    Eigen::Vector3d top = 0.5 * (b.bounds_min + b.bounds_max);
    top.z() = b.top_height_m;
    if (SeenBy(cameras, top)) seen.push_back(static_cast<int>(i));
  }
  for (std::size_t i = seen.size(); i > 1; --i)
    std::swap(seen[i - 1], seen[rng->UniformInt(0, static_cast<int>(i) - 1)]);
  return seen;
}

// Demolishes the first demolished_share of the candidates and raises or lowers the next
// height_changed_share of them, recording each change in edit->truth (one entry per building).
void DemolishAndChangeHeights(const TownChangeOptions& o, const std::vector<int>& seen, Rng* rng,
                              TownEdit* edit) {
  Town& town = edit->edited;
  const int n_demolish = static_cast<int>(std::lround(o.demolished_share * seen.size()));
  const int n_height = static_cast<int>(std::lround(o.height_changed_share * seen.size()));
  for (int k = 0; k < static_cast<int>(seen.size()) && k < n_demolish + n_height; ++k) {
    Building& b = town.buildings[seen[k]];
    BuildingChangeTruth& t = edit->truth[seen[k]];
    if (k < n_demolish) {
      const std::uint16_t id = b.id;
      town.triangles.erase(std::remove_if(town.triangles.begin(), town.triangles.end(),
                                          [&](const SceneTriangle& s) { return s.instance == id; }),
                           town.triangles.end());
      t.label = "demolished";
      t.instance = 0;
      continue;
    }
    double dh = rng->Uniform(o.min_abs_dh_m, o.max_abs_dh_m);
    const bool lower = rng->Bernoulli(0.5) && b.eave_height_m - dh >= 3.0;
    if (lower) dh = -dh;
    ChangeHeight(&town, &b, dh);
    t.label = "height_changed";
    t.dh_m = dh;
  }
}

// Whether the plot r (w x d m) is clear of buildings (4 m apart) and of roads.
bool PlotIsFree(const Town& town, const Rect2& r, double w, double d) {
  bool free = true;
  for (const Building& b : town.buildings) {
    const Rect2 bb{b.bounds_min.x(), b.bounds_min.y(), b.bounds_max.x(), b.bounds_max.y()};
    if (Overlaps(r, bb, 4.0)) free = false;
  }
  for (double fx : {0.0, 0.5, 1.0})
    for (double fy : {0.0, 0.5, 1.0}) {
      const Material m = town.GroundAt(r.x0 + fx * w, r.y0 + fy * d).material;
      if (m == Material::kRoad || m == Material::kAsphalt) free = false;
    }
  return free;
}

// Removes the trees, hedges and cars (instance 0) with a vertex on the plot r grown by 1 m.
void ClearPlot(Town* town, const Rect2& r) {
  const Rect2 plot{r.x0 - 1, r.y0 - 1, r.x1 + 1, r.y1 + 1};
  town->triangles.erase(std::remove_if(town->triangles.begin(), town->triangles.end(),
                                       [&](const SceneTriangle& s) {
                                         if (s.instance != 0) return false;
                                         for (const V3f& v : s.v)
                                           if (plot.Contains(v.x(), v.y())) return true;
                                         return false;
                                       }),
                        town->triangles.end());
}

// New buildings: boxes on free ground that a camera sees (not on roads, clear of buildings), each
// with a "new" entry in edit->truth.
void AddNewBuildings(const std::vector<Camera>& cameras, const TownChangeOptions& o, Rng* rng,
                     TownEdit* edit) {
  Town& town = edit->edited;
  int added = 0;
  for (int attempt = 0; attempt < 400 && added < o.new_buildings; ++attempt) {
    const Camera& cam = cameras[rng->UniformInt(0, static_cast<int>(cameras.size()) - 1)];
    const Eigen::Vector2d px(rng->Uniform(0.15, 0.85) * cam.width(),
                             rng->Uniform(0.3, 0.9) * cam.height());
    const Eigen::Vector3d ray = cam.RayDirection(px);
    if (!(ray.z() < -1e-3)) continue;
    const Eigen::Vector3d g = cam.C() - cam.C().z() / ray.z() * ray;
    const double w = rng->Uniform(10, 18), d = rng->Uniform(10, 18), h = rng->Uniform(6, 18);
    const Rect2 r{g.x() - w / 2, g.y() - d / 2, g.x() + w / 2, g.y() + d / 2};
    if (!PlotIsFree(town, r, w, d) || town.buildings.size() >= 65535) continue;
    ClearPlot(&town, r);
    const auto inst = static_cast<std::uint16_t>(town.buildings.size() + 1);
    AddBoxBuilding(&town, r, h, inst, rng->Seed32());
    ++added;
    BuildingChangeTruth t;
    t.id = "n" + std::to_string(added);
    t.label = "new";
    t.height_m = h;
    t.instance = inst;
    for (int c = 0; c < 4; ++c) {
      const double x = (c == 1 || c == 2) ? r.x1 : r.x0, y = c >= 2 ? r.y1 : r.y0;
      t.footprint.emplace_back(x + o.origin.x(), y + o.origin.y());
    }
    edit->truth.push_back(t);
  }
}

}  // namespace

TownEdit EditTown(const Town& original, const std::vector<Camera>& cameras,
                  const TownChangeOptions& o, std::uint64_t seed) {
  ThrowIfInvalid(o.Validate().Prefixed("changes"));
  SKYSWEEP_REQUIRE(!cameras.empty()) << "EditTown needs the flight's cameras";
  TownEdit edit;
  edit.edited = original;
  Town& town = edit.edited;
  Rng rng(seed * 0x2545f4914f6cdd1dULL + 17);
  // Candidates: buildings whose roof centre a camera sees, in a seeded order.
  const std::vector<int> seen = SeenBuildingsShuffled(town, cameras, &rng);
  for (const Building& b : town.buildings) {
    BuildingChangeTruth t;
    t.id = ModelId(b.id);
    t.label = "unchanged";
    t.instance = b.id;
    edit.truth.push_back(t);
  }
  DemolishAndChangeHeights(o, seen, &rng, &edit);
  AddNewBuildings(cameras, o, &rng, &edit);
  return edit;
}

// ---------------------------------------------------------------------------------------------
// Writers

namespace {

// A building's model surfaces, model file coordinates: its LoD2 triangles (walls and roofs; an
// LoD2 model has no balconies), or its LoD1 prisms (each footprint rectangle extruded to mid-roof
// height).
std::vector<std::array<Eigen::Vector3d, 3>> ModelTriangles(const Town& town, const Building& b,
                                                           const TownChangeOptions& o) {
  std::vector<std::array<Eigen::Vector3d, 3>> out;
  if (!o.lod1) {
    for (const SceneTriangle& t : town.triangles)
      if (t.instance == b.id && t.material != Material::kBalcony)
        out.push_back({t.v[0].cast<double>() + o.origin, t.v[1].cast<double>() + o.origin,
                       t.v[2].cast<double>() + o.origin});
    return out;
  }
  const double h = 0.5 * (b.eave_height_m + b.top_height_m);
  for (const Rect2& r : b.footprint) {
    const Eigen::Vector3d c[8] = {{r.x0, r.y0, 0}, {r.x1, r.y0, 0}, {r.x1, r.y1, 0},
                                  {r.x0, r.y1, 0}, {r.x0, r.y0, h}, {r.x1, r.y0, h},
                                  {r.x1, r.y1, h}, {r.x0, r.y1, h}};
    const int quads[5][4] = {{4, 5, 6, 7}, {0, 1, 5, 4}, {1, 2, 6, 5}, {2, 3, 7, 6}, {3, 0, 4, 7}};
    for (const auto& q : quads) {
      out.push_back({c[q[0]] + o.origin, c[q[1]] + o.origin, c[q[2]] + o.origin});
      out.push_back({c[q[0]] + o.origin, c[q[2]] + o.origin, c[q[3]] + o.origin});
    }
  }
  return out;
}

void WriteText(const std::string& path, const std::function<void(std::ostream&)>& write) {
  WriteFileAtomically(path, [&](const std::string& temp) {
    std::ofstream f(temp);
    write(f);
    f.close();
    SKYSWEEP_REQUIRE(f.good()) << temp << ": write error";
  });
}

}  // namespace

void WriteCityModelObj(const Town& town, const TownChangeOptions& o, const std::string& path) {
  WriteText(path, [&](std::ostream& f) {
    f << "# skysweep synthetic city model (" << (o.lod1 ? "LoD1" : "LoD2")
      << "), one group per building\n"
      << std::fixed << std::setprecision(4);
    long long base = 1;
    for (const Building& b : town.buildings) {
      const auto tris = ModelTriangles(town, b, o);
      if (tris.empty()) continue;
      f << "o " << ModelId(b.id) << "\n";
      for (const auto& t : tris)
        for (const auto& v : t) f << "v " << v.x() << " " << v.y() << " " << v.z() << "\n";
      for (std::size_t i = 0; i < tris.size(); ++i, base += 3)
        f << "f " << base << " " << base + 1 << " " << base + 2 << "\n";
    }
  });
}

void WriteCityModelCityGml(const Town& town, const TownChangeOptions& o, const std::string& path) {
  WriteText(path, [&](std::ostream& f) {
    f << "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n"
         "<core:CityModel xmlns:core=\"http://www.opengis.net/citygml/2.0\" "
         "xmlns:bldg=\"http://www.opengis.net/citygml/building/2.0\" "
         "xmlns:gml=\"http://www.opengis.net/gml\">\n"
      << std::fixed << std::setprecision(4);
    const char* lod = o.lod1 ? "lod1MultiSurface" : "lod2MultiSurface";
    for (const Building& b : town.buildings) {
      const auto tris = ModelTriangles(town, b, o);
      if (tris.empty()) continue;
      f << " <core:cityObjectMember>\n  <bldg:Building gml:id=\"" << ModelId(b.id) << "\">\n"
        << "   <bldg:" << lod << "><gml:MultiSurface>\n";
      for (const auto& t : tris) {
        f << "    <gml:surfaceMember><gml:Polygon><gml:exterior><gml:LinearRing><gml:posList "
             "srsDimension=\"3\">";
        for (int k = 0; k < 4; ++k) {
          const Eigen::Vector3d& v = t[k % 3];
          f << (k ? " " : "") << v.x() << " " << v.y() << " " << v.z();
        }
        f << "</gml:posList></gml:LinearRing></gml:exterior></gml:Polygon></gml:surfaceMember>\n";
      }
      f << "   </gml:MultiSurface></bldg:" << lod << ">\n  </bldg:Building>\n"
        << " </core:cityObjectMember>\n";
    }
    f << "</core:CityModel>\n";
  });
}

void WriteTownTransform(const TownChangeOptions& o, std::uint64_t seed, const std::string& path) {
  // The exact registration is the identity after removing the origin; the written one carries
  // the chosen error (random direction and axis from the seed).
  Rng rng(seed * 0x9e3779b97f4a7c15ULL + 5);
  auto random_unit = [&]() {
    Eigen::Vector3d v;
    do v = Eigen::Vector3d(rng.Uniform(-1, 1), rng.Uniform(-1, 1), rng.Uniform(-1, 1));
    while (v.norm() < 0.1 || v.norm() > 1);
    return Eigen::Vector3d(v.normalized());
  };
  const Eigen::Vector3d t = o.registration_error_m * random_unit();
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(o.registration_error_deg * M_PI / 180.0, random_unit()).toRotationMatrix();
  json j;
  j["origin"] = {o.origin.x(), o.origin.y(), o.origin.z()};
  j["scale"] = 1.0;
  j["rotation"] = json::array();
  for (int i = 0; i < 3; ++i) j["rotation"].push_back({R(i, 0), R(i, 1), R(i, 2)});
  j["translation"] = {t.x(), t.y(), t.z()};
  WriteText(path, [&](std::ostream& f) { f << std::setprecision(17) << j.dump(2) << "\n"; });
}

void WriteChangeTruth(const std::vector<BuildingChangeTruth>& truth, const std::string& path) {
  json buildings = json::array(), fresh = json::array();
  for (const BuildingChangeTruth& t : truth) {
    json j{{"id", t.id}, {"label", t.label}, {"frames", t.frames}};
    if (t.label == "new") {
      json footprint = json::array();
      for (const auto& p : t.footprint) footprint.push_back({p.x(), p.y()});
      j["height_m"] = t.height_m;
      j["footprint"] = footprint;
      fresh.push_back(j);
    } else {
      if (t.label == "height_changed") j["dh_m"] = t.dh_m;
      buildings.push_back(j);
    }
  }
  WriteText(path, [&](std::ostream& f) {
    f << json{{"buildings", buildings}, {"new", fresh}}.dump(1) << "\n";
  });
}

}  // namespace skysweep::synth
