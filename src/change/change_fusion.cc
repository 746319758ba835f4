// Fusion of the key-frames' change evidence over a sequence, the JSON of both, and the overlay.
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <set>

#include "skysweep/change/change.h"
#include "skysweep/core/error.h"
#include "skysweep/core/state_bytes.h"

namespace skysweep::change {

using nlohmann::json;

ChangeFusion::ChangeFusion(const CityModel& model, const ChangeOptions& options)
    : model_(model), options_(options), acc_(model.buildings.size()) {
  ThrowIfInvalid(options.Validate());
}

namespace {

// Share of the smaller cell set that the other covers (both sorted).
double CellOverlap(const std::vector<Eigen::Vector2i>& a, const std::vector<Eigen::Vector2i>& b) {
  if (a.empty() || b.empty()) return 0;
  auto less = [](const Eigen::Vector2i& p, const Eigen::Vector2i& q) {
    return p.x() < q.x() || (p.x() == q.x() && p.y() < q.y());
  };
  std::vector<Eigen::Vector2i> common;
  std::set_intersection(a.begin(), a.end(), b.begin(), b.end(), std::back_inserter(common), less);
  return static_cast<double>(common.size()) / std::min(a.size(), b.size());
}

std::vector<Eigen::Vector2i> CellUnion(const std::vector<Eigen::Vector2i>& a,
                                       const std::vector<Eigen::Vector2i>& b) {
  auto less = [](const Eigen::Vector2i& p, const Eigen::Vector2i& q) {
    return p.x() < q.x() || (p.x() == q.x() && p.y() < q.y());
  };
  std::vector<Eigen::Vector2i> out;
  std::set_union(a.begin(), a.end(), b.begin(), b.end(), std::back_inserter(out), less);
  return out;
}

// Convex hull (counter-clockwise, Andrew's monotone chain) of the cells' corners.
std::vector<Eigen::Vector2d> CellHull(const std::vector<Eigen::Vector2i>& cells) {
  std::vector<Eigen::Vector2d> pts;
  for (const auto& c : cells)
    for (int k = 0; k < 4; ++k) pts.emplace_back(c.x() + (k & 1), c.y() + (k >> 1));
  std::sort(pts.begin(), pts.end(), [](const Eigen::Vector2d& p, const Eigen::Vector2d& q) {
    return p.x() < q.x() || (p.x() == q.x() && p.y() < q.y());
  });
  pts.erase(std::unique(pts.begin(), pts.end()), pts.end());
  if (pts.size() < 3) return pts;
  auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
  };
  std::vector<Eigen::Vector2d> hull(2 * pts.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < pts.size(); ++i) {
    while (k >= 2 && cross(hull[k - 2], hull[k - 1], pts[i]) <= 0) --k;
    hull[k++] = pts[i];
  }
  for (std::size_t i = pts.size() - 1, t = k + 1; i-- > 0;) {
    while (k >= t && cross(hull[k - 2], hull[k - 1], pts[i]) <= 0) --k;
    hull[k++] = pts[i];
  }
  hull.resize(k - 1);
  return hull;
}

}  // namespace

void ChangeFusion::Add(const KeyFrameChange& frame) {
  for (const BuildingEvidence& e : frame.buildings) {
    if (e.building < 0 || e.building >= static_cast<int>(acc_.size())) continue;
    if (e.measured_pixels < options_.min_pixels) continue;  // seen, not measured
    Accumulator& a = acc_[e.building];
    a.measured += e.measured_pixels;
    a.gone_weighted += e.gone_share * e.measured_pixels;
    a.roof_height_weighted += e.model_roof_height * e.measured_pixels;
    a.key_frames.push_back(frame.image);
    if (e.roof_pixels >= options_.min_pixels && e.sigma_dh > 0) {
      const double w = 1.0 / (e.sigma_dh * e.sigma_dh);
      a.roof += e.roof_pixels;
      a.inv_var += w;
      a.dh_weighted += w * e.dh;
      a.spread_weighted += e.dh_spread * e.roof_pixels;
      a.step_weighted += e.sigma_step * e.roof_pixels;
    }
  }
  for (const NewBuildingEvidence& c : frame.new_buildings) {
    NewAccumulator* match = nullptr;
    for (NewAccumulator& n : new_)
      if (CellOverlap(n.cells, c.cells) >= 0.3) {
        match = &n;
        break;
      }
    if (match == nullptr) {
      new_.emplace_back();
      match = &new_.back();
    }
    match->cells = CellUnion(match->cells, c.cells);
    match->height_weighted += c.height * c.pixels;
    match->ground_weighted += c.ground_z * c.pixels;
    match->probability_weighted += c.probability * c.pixels;
    match->pixels += c.pixels;
    match->key_frames.push_back(frame.image);
  }
}

ChangeSummary ChangeFusion::Result() const {
  ChangeSummary out;
  for (std::size_t b = 0; b < acc_.size(); ++b) {
    const Accumulator& a = acc_[b];
    BuildingEvidence e;
    e.building = static_cast<int>(b);
    e.id = model_.buildings[b].id;
    e.measured_pixels = a.measured;
    e.roof_pixels = a.roof;
    e.gone_share = a.measured > 0 ? a.gone_weighted / a.measured : 0;
    e.model_roof_height = a.measured > 0 ? a.roof_height_weighted / a.measured : 0;
    if (a.inv_var > 0) {
      e.dh = a.dh_weighted / a.inv_var;
      e.sigma_dh = 1.0 / std::sqrt(a.inv_var);
      e.dh_spread = a.spread_weighted / a.roof;
      e.sigma_step = a.step_weighted / a.roof;
      e.lod = std::max(options_.min_lod_m, 1.96 * e.sigma_dh);
    }
    LabelEvidence(options_, &e);
    FusedBuilding f;
    f.building = e.building;
    f.id = e.id;
    f.label = e.label;
    f.probability = e.probability;
    f.dh = e.dh;
    f.lod = e.lod;
    f.sigma_dh = e.sigma_dh;
    f.gone_share = e.gone_share;
    f.measured_pixels = e.measured_pixels;
    f.roof_pixels = e.roof_pixels;
    f.key_frames = a.key_frames;
    out.buildings.push_back(std::move(f));
  }
  for (const NewAccumulator& n : new_) {
    FusedNewBuilding f;
    f.id = "new-" + std::to_string(out.new_buildings.size() + 1);
    f.cells = n.cells;
    f.area_m2 = static_cast<double>(n.cells.size());
    f.height = n.height_weighted / n.pixels;
    const double ground_local = n.ground_weighted / n.pixels;
    f.ground_z = ground_local + model_.transform.origin.z();
    f.probability = n.probability_weighted / n.pixels;
    for (const Eigen::Vector2d& p : CellHull(n.cells))
      f.footprint.push_back(p + model_.transform.origin.head<2>());
    f.key_frames = n.key_frames;
    out.new_buildings.push_back(std::move(f));
  }
  return out;
}

// ---------------------------------------------------------------------------------------------
// JSON

namespace {
double Round(double v, double unit) { return std::round(v / unit) * unit; }

json EvidenceJson(const BuildingEvidence& e) {
  return json{{"id", e.id},
              {"label", ToString(e.label)},
              {"probability", Round(e.probability, 1e-3)},
              {"dh_m", Round(e.dh, 1e-3)},
              {"lod_m", Round(e.lod, 1e-3)},
              {"dh_spread_m", Round(e.dh_spread, 1e-3)},
              {"gone_share", Round(e.gone_share, 1e-3)},
              {"model_pixels", e.model_pixels},
              {"measured_pixels", e.measured_pixels},
              {"roof_pixels", e.roof_pixels}};
}

json CellsJson(const std::vector<Eigen::Vector2i>& cells) {
  json j = json::array();
  for (const auto& c : cells) j.push_back({c.x(), c.y()});
  return j;
}
}  // namespace

json KeyFrameChangeToJson(const CityModel& model, const KeyFrameChange& change) {
  json j;
  j["image"] = change.image;
  j["city_model"] = model.source;
  json buildings = json::array();
  for (const BuildingEvidence& e : change.buildings) buildings.push_back(EvidenceJson(e));
  j["buildings"] = buildings;
  json fresh = json::array();
  for (const NewBuildingEvidence& c : change.new_buildings) {
    fresh.push_back(json{{"roi", c.roi},
                         {"label", "new"},
                         {"probability", Round(c.probability, 1e-3)},
                         {"height_m", Round(c.height, 1e-3)},
                         {"area_m2", c.area_m2()},
                         {"pixels", c.pixels}});
  }
  j["new"] = fresh;
  return j;
}

json ChangeSummaryToJson(const CityModel& model, const ChangeSummary& s,
                         const ChangeOptions& options) {
  json j;
  j["city_model"] = model.source;
  j["options"] = options;
  json counts;
  for (ChangeLabel l : {ChangeLabel::kUnchanged, ChangeLabel::kDemolished,
                        ChangeLabel::kHeightChanged, ChangeLabel::kNew, ChangeLabel::kUnobserved})
    counts[ToString(l)] = s.Count(l);
  j["counts"] = counts;
  json buildings = json::array();
  for (const FusedBuilding& f : s.buildings) {
    buildings.push_back(json{{"id", f.id},
                             {"label", ToString(f.label)},
                             {"probability", Round(f.probability, 1e-3)},
                             {"dh_m", Round(f.dh, 1e-3)},
                             {"lod_m", Round(f.lod, 1e-3)},
                             {"gone_share", Round(f.gone_share, 1e-3)},
                             {"measured_pixels", f.measured_pixels},
                             {"roof_pixels", f.roof_pixels},
                             {"model_height_m", Round(model.buildings[f.building].height(), 1e-3)},
                             {"key_frames", f.key_frames}});
  }
  j["buildings"] = buildings;
  json fresh = json::array();
  for (const FusedNewBuilding& f : s.new_buildings) {
    json footprint = json::array();
    for (const auto& p : f.footprint) footprint.push_back({Round(p.x(), 1e-3), Round(p.y(), 1e-3)});
    fresh.push_back(json{{"id", f.id},
                         {"label", "new"},
                         {"probability", Round(f.probability, 1e-3)},
                         {"height_m", Round(f.height, 1e-3)},
                         {"area_m2", f.area_m2},
                         {"ground_z", Round(f.ground_z, 1e-3)},
                         {"footprint", footprint},
                         {"cells_local", CellsJson(f.cells)},
                         {"key_frames", f.key_frames}});
  }
  j["new"] = fresh;
  return j;
}

namespace {

constexpr std::uint32_t kFusionStateVersion = 1;

}  // namespace

std::string ChangeFusion::SaveState() const {
  StateWriter w;
  w.Put(kFusionStateVersion);
  w.Put<std::uint64_t>(acc_.size());
  for (const Accumulator& a : acc_) {
    w.Put(a.measured);
    w.Put(a.roof);
    for (double v : {a.gone_weighted, a.roof_height_weighted, a.inv_var, a.dh_weighted,
                     a.spread_weighted, a.step_weighted}) {
      w.Put(v);
    }
    w.PutStrings(a.key_frames);
  }
  w.Put<std::uint64_t>(new_.size());
  for (const NewAccumulator& a : new_) {
    std::vector<std::int32_t> cells;
    for (const Eigen::Vector2i& c : a.cells) cells.insert(cells.end(), {c.x(), c.y()});
    w.PutVector(cells);
    for (double v : {a.height_weighted, a.ground_weighted, a.probability_weighted}) w.Put(v);
    w.Put(a.pixels);
    w.PutStrings(a.key_frames);
  }
  return w.Take();
}

void ChangeFusion::LoadState(std::string_view bytes, const std::string& source) {
  StateReader r(bytes, source);
  std::uint32_t version = 0;
  r.Get(&version);
  SKYSWEEP_REQUIRE(version == kFusionStateVersion)
      << source << ": change fusion state version " << version << ", expected "
      << kFusionStateVersion;
  std::uint64_t n = 0;
  r.Get(&n);
  SKYSWEEP_REQUIRE(n == acc_.size())
      << source << ": change state holds " << n << " buildings, the city model " << acc_.size();
  std::vector<Accumulator> acc(n);
  for (Accumulator& a : acc) {
    r.Get(&a.measured);
    r.Get(&a.roof);
    for (double* v : {&a.gone_weighted, &a.roof_height_weighted, &a.inv_var, &a.dh_weighted,
                      &a.spread_weighted, &a.step_weighted}) {
      r.Get(v);
    }
    a.key_frames = r.GetStrings();
  }
  r.Get(&n);
  std::vector<NewAccumulator> added;
  for (std::uint64_t i = 0; i < n; ++i) {
    NewAccumulator a;
    std::vector<std::int32_t> cells;
    r.GetVector(&cells);
    SKYSWEEP_REQUIRE(cells.size() % 2 == 0) << source << ": odd cell list";
    for (std::size_t c = 0; c < cells.size(); c += 2) a.cells.emplace_back(cells[c], cells[c + 1]);
    for (double* v : {&a.height_weighted, &a.ground_weighted, &a.probability_weighted}) r.Get(v);
    r.Get(&a.pixels);
    a.key_frames = r.GetStrings();
    added.push_back(std::move(a));
  }
  SKYSWEEP_REQUIRE(r.AtEnd()) << source << ": unexpected bytes after the change state";
  acc_ = std::move(acc);
  new_ = std::move(added);
}

}  // namespace skysweep::change
