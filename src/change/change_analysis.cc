// Per-key-frame change evidence (model buildings and new-building candidates), the labelling rule
// shared by key-frames and the fused sequence, and the fusion.
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "core/json_checked.h"
#include "skysweep/change/change.h"
#include "skysweep/core/error.h"
#include "skysweep/io/roi_mask.h"

namespace skysweep::change {

using ::skysweep::internal::JsonValue;
using ::skysweep::internal::RejectUnknownKeys;

// ---------------------------------------------------------------------------------------------
// Options and labels

std::string ChangeOptions::Validate() const {
  std::ostringstream e;
  if (!(ground_tolerance_m > 0 && ground_tolerance_m < 100))
    e << "ground_tolerance_m must be in (0, 100), got " << ground_tolerance_m;
  else if (!(demolished_share > 0 && demolished_share <= 1))
    e << "demolished_share must be in (0, 1], got " << demolished_share;
  else if (!(min_lod_m > 0 && min_lod_m < 100))
    e << "min_lod_m must be in (0, 100), got " << min_lod_m;
  else if (!(correlation_pixels >= 1 && correlation_pixels < 1e6))
    e << "correlation_pixels must be in [1, 1e6), got " << correlation_pixels;
  else if (min_pixels < 1)
    e << "min_pixels must be >= 1, got " << min_pixels;
  else if (!(roof_min_up > 0 && roof_min_up <= 1))
    e << "roof_min_up must be in (0, 1], got " << roof_min_up;
  else if (!(new_min_height_m > 0 && new_min_height_m < 1000))
    e << "new_min_height_m must be in (0, 1000), got " << new_min_height_m;
  else if (!(new_min_area_m2 > 0 && new_min_area_m2 < 1e7))
    e << "new_min_area_m2 must be in (0, 1e7), got " << new_min_area_m2;
  else if (!(new_max_model_overlap >= 0 && new_max_model_overlap <= 1))
    e << "new_max_model_overlap must be in [0, 1], got " << new_max_model_overlap;
  else if (!(max_height_change_m >= 0 && max_height_change_m < 1000))
    e << "max_height_change_m must be in [0, 1000), got " << max_height_change_m;
  else if (num_threads < 0)
    e << "num_threads must be >= 0, got " << num_threads;
  return e.str();
}

void to_json(nlohmann::json& j, const ChangeOptions& o) {
  j = nlohmann::json{{"ground_tolerance_m", o.ground_tolerance_m},
                     {"demolished_share", o.demolished_share},
                     {"min_lod_m", o.min_lod_m},
                     {"correlation_pixels", o.correlation_pixels},
                     {"min_pixels", o.min_pixels},
                     {"roof_min_up", o.roof_min_up},
                     {"new_min_height_m", o.new_min_height_m},
                     {"new_min_area_m2", o.new_min_area_m2},
                     {"new_max_model_overlap", o.new_max_model_overlap},
                     {"max_height_change_m", o.max_height_change_m}};
}

void from_json(const nlohmann::json& j, ChangeOptions& o) {
  ChangeOptions d;
  RejectUnknownKeys(j, nlohmann::json(d), "change option");
  o.ground_tolerance_m = JsonValue(j, "ground_tolerance_m", d.ground_tolerance_m);
  o.demolished_share = JsonValue(j, "demolished_share", d.demolished_share);
  o.min_lod_m = JsonValue(j, "min_lod_m", d.min_lod_m);
  o.correlation_pixels = JsonValue(j, "correlation_pixels", d.correlation_pixels);
  o.min_pixels = JsonValue(j, "min_pixels", d.min_pixels);
  o.roof_min_up = JsonValue(j, "roof_min_up", d.roof_min_up);
  o.new_min_height_m = JsonValue(j, "new_min_height_m", d.new_min_height_m);
  o.new_min_area_m2 = JsonValue(j, "new_min_area_m2", d.new_min_area_m2);
  o.new_max_model_overlap = JsonValue(j, "new_max_model_overlap", d.new_max_model_overlap);
  o.max_height_change_m = JsonValue(j, "max_height_change_m", d.max_height_change_m);
}

const char* ToString(ChangeLabel label) {
  switch (label) {
    case ChangeLabel::kUnchanged:
      return "unchanged";
    case ChangeLabel::kDemolished:
      return "demolished";
    case ChangeLabel::kHeightChanged:
      return "height_changed";
    case ChangeLabel::kNew:
      return "new";
    case ChangeLabel::kUnobserved:
      return "unobserved";
  }
  return "unobserved";
}

namespace {

double Logistic(double x) { return 1.0 / (1.0 + std::exp(-x)); }
double NormalCdf(double z) { return 0.5 * std::erfc(-z / std::sqrt(2.0)); }

// Median (and 1.4826 * MAD) of v; v is reordered.
std::pair<double, double> MedianAndSpread(std::vector<double>* v) {
  if (v->empty()) return {0.0, 0.0};
  auto median = [](std::vector<double>* x) {
    const std::size_t m = x->size() / 2;
    std::nth_element(x->begin(), x->begin() + m, x->end());
    double med = (*x)[m];
    if (x->size() % 2 == 0) med = 0.5 * (med + *std::max_element(x->begin(), x->begin() + m));
    return med;
  };
  const double med = median(v);
  std::vector<double> dev(v->size());
  for (std::size_t i = 0; i < v->size(); ++i) dev[i] = std::abs((*v)[i] - med);
  return {med, 1.4826 * median(&dev)};
}

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const std::size_t k = std::min(v.size() - 1, static_cast<std::size_t>(q * (v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

// Level of detection (95 %) of dh: its standard error (the larger of the pixels' spread and the
// sweep's step, over the independent samples) and the floor.
void SetLevelOfDetection(const ChangeOptions& o, BuildingEvidence* e) {
  const double n_eff = std::max(1.0, e->roof_pixels / o.correlation_pixels);
  e->sigma_dh = 1.2533 * std::max(e->dh_spread, e->sigma_step) / std::sqrt(n_eff);
  e->lod = std::max(o.min_lod_m, 1.96 * e->sigma_dh);
}

}  // namespace

void LabelEvidence(const ChangeOptions& o, BuildingEvidence* e) {
  if (e->measured_pixels < o.min_pixels) {
    e->label = ChangeLabel::kUnobserved;
    e->probability = 0;
    return;
  }
  // Demolished: most of the measured surface lies at ground level (slope 0.08 of share).
  const double p_demolished = Logistic((e->ground_share - o.demolished_share) / 0.08);
  if (e->ground_share >= o.demolished_share) {
    e->label = ChangeLabel::kDemolished;
    e->probability = p_demolished;
    return;
  }
  if (e->roof_pixels < o.min_pixels) {  // standing, but its roof is not seen
    e->label = ChangeLabel::kUnobserved;
    e->probability = 0;
    return;
  }
  const double sigma = std::max(e->lod / 1.96, 1e-6);
  const double p_changed = NormalCdf((std::abs(e->dh) - e->lod) / sigma);
  if (std::abs(e->dh) > e->lod) {
    e->label = ChangeLabel::kHeightChanged;
    e->probability = (1 - p_demolished) * p_changed;
  } else {
    e->label = ChangeLabel::kUnchanged;
    e->probability = (1 - p_demolished) * (1 - p_changed);
  }
}

// ---------------------------------------------------------------------------------------------
// One key-frame

namespace {

struct PixelGeometry {
  Vector3d r00, rdx, rdy;  // ray of pixel (x, y) = r00 + (x + .5) rdx + (y + .5) rdy, cam z = 1
  explicit PixelGeometry(const Camera& c)
      : r00(c.R() * Vector3d(-c.cx() / c.fx(), -c.cy() / c.fy(), 1.0)),
        rdx(c.R().col(0) / c.fx()),
        rdy(c.R().col(1) / c.fy()) {}
  Vector3d Ray(int x, int y) const { return r00 + (x + 0.5) * rdx + (y + 0.5) * rdy; }
};

std::vector<BuildingEvidence> ModelBuildingEvidence(const CityModel& model, const ModelView& view,
                                                    const KeyFrameMeasurement& m,
                                                    const ChangeOptions& o) {
  const int W = view.depth.width(), H = view.depth.height();
  const PixelGeometry geo(view.camera);
  const Vector3d C = view.camera.C();
  const Vector3d up = model.transform.UpInSequence() / model.transform.scale;
  std::vector<int> slot(model.buildings.size(), -1);
  std::vector<BuildingEvidence> out;
  std::vector<std::vector<double>> dh(view.visible.size()), step(view.visible.size());
  std::vector<long long> ground(view.visible.size(), 0);
  for (const ModelView::Visible& v : view.visible) {
    slot[v.building] = static_cast<int>(out.size());
    BuildingEvidence e;
    e.building = v.building;
    e.id = model.buildings[v.building].id;
    e.model_pixels = v.pixels;
    out.push_back(e);
  }
  for (int y = 0; y < H; ++y) {
    for (int x = 0; x < W; ++x) {
      const int b = view.BuildingAt(x, y);
      if (b < 0) continue;
      const double z = m.depth(x, y);
      if (!(z > 0)) continue;
      const int s = slot[b];
      BuildingEvidence& e = out[s];
      ++e.measured_pixels;
      const Vector3d r = geo.Ray(x, y);
      const double h_measured = up.dot(C + z * r - model.transform.translation);
      const double ground_seq = model.buildings[b].ground_z;
      // Heights in the model frame: HeightOf() of a point, minus the building's ground.
      if (h_measured - ground_seq <= o.ground_tolerance_m) ++ground[s];
      if (view.up(x, y) < o.roof_min_up) continue;
      const double z_model = view.depth(x, y);
      ++e.roof_pixels;
      dh[s].push_back((z - z_model) * up.dot(r));
      // One plane step in inverse depth at this depth, as height along the ray.
      step[s].push_back(z * z * m.inverse_depth_step * std::abs(up.dot(r)));
    }
  }
  for (std::size_t s = 0; s < out.size(); ++s) {
    BuildingEvidence& e = out[s];
    e.ground_share = e.measured_pixels > 0 ? static_cast<double>(ground[s]) / e.measured_pixels : 0;
    std::tie(e.dh, e.dh_spread) = MedianAndSpread(&dh[s]);
    e.sigma_step = MedianAndSpread(&step[s]).first;
    SetLevelOfDetection(o, &e);
    LabelEvidence(o, &e);
  }
  return out;
}

std::vector<NewBuildingEvidence> NewBuildingCandidates(const CityModel& model,
                                                       const ModelView& view,
                                                       const KeyFrameMeasurement& m,
                                                       const ChangeOptions& o) {
  const int W = view.depth.width(), H = view.depth.height();
  std::vector<Roi> detector;
  std::vector<int> index;  // into m.rois
  for (std::size_t i = 0; i < m.rois.size(); ++i) {
    if (m.rois[i].label == "city model") continue;
    detector.push_back(m.rois[i]);
    index.push_back(static_cast<int>(i));
  }
  std::vector<NewBuildingEvidence> out;
  if (detector.empty()) return out;
  // Each box's pixels: its outline where it has one (the first box wins on overlaps), else the
  // box itself.
  const ImageU16 labels = RasterizeOutlines(detector, W, H);
  const PixelGeometry geo(view.camera);
  const Vector3d C = view.camera.C();
  for (std::size_t k = 0; k < detector.size(); ++k) {
    const Roi box = detector[k].Clipped(W, H);
    if (box.empty()) continue;
    const bool masked = !detector[k].outline.empty();
    long long pixels = 0, on_model = 0;
    std::vector<double> heights;
    std::vector<Eigen::Vector2d> plans;
    const int x0 = static_cast<int>(std::floor(box.x0)), x1 = static_cast<int>(std::ceil(box.x1));
    const int y0 = static_cast<int>(std::floor(box.y0)), y1 = static_cast<int>(std::ceil(box.y1));
    for (int y = y0; y < y1; ++y) {
      for (int x = x0; x < x1; ++x) {
        if (masked && labels(x, y) != k + 1) continue;
        ++pixels;
        if (view.BuildingAt(x, y) >= 0) {
          ++on_model;
          continue;
        }
        const double z = m.depth(x, y);
        if (!(z > 0)) continue;
        const Vector3d X = C + z * geo.Ray(x, y);
        plans.push_back(model.PlanOf(X));
        heights.push_back(model.HeightOf(X));
      }
    }
    if (pixels == 0 || on_model > o.new_max_model_overlap * pixels || plans.empty()) continue;
    // Ground under the candidate: the model's ground near the median plan position.
    std::vector<double> px, py;
    for (const auto& p : plans) {
      px.push_back(p.x());
      py.push_back(p.y());
    }
    const Eigen::Vector2d centre(Quantile(px, 0.5), Quantile(py, 0.5));
    NewBuildingEvidence c;
    c.roi = index[k];
    c.ground_z = model.GroundNear(centre);
    std::set<std::pair<int, int>> cells;
    std::vector<double> elevated;
    for (std::size_t i = 0; i < plans.size(); ++i) {
      const double h = heights[i] - c.ground_z;
      if (h < o.new_min_height_m) continue;
      elevated.push_back(h);
      cells.emplace(static_cast<int>(std::floor(plans[i].x())),
                    static_cast<int>(std::floor(plans[i].y())));
    }
    if (elevated.size() < static_cast<std::size_t>(o.min_pixels)) continue;
    if (elevated.size() < 0.3 * plans.size()) continue;  // mostly ground: not a building
    for (const auto& [cx, cy] : cells) c.cells.emplace_back(cx, cy);
    if (c.area_m2() < o.new_min_area_m2) continue;
    c.pixels = static_cast<long long>(elevated.size());
    c.height = Quantile(elevated, 0.9);
    c.probability = Logistic((c.height - o.new_min_height_m) / 1.0) *
                    Logistic((c.area_m2() - o.new_min_area_m2) / (0.25 * o.new_min_area_m2));
    out.push_back(std::move(c));
  }
  return out;
}

}  // namespace

KeyFrameChange AnalyseKeyFrame(const CityModel& model, const ModelView& view,
                               const KeyFrameMeasurement& m, const ChangeOptions& options) {
  const std::string error = options.Validate();
  SKYSWEEP_REQUIRE(error.empty()) << error;
  SKYSWEEP_REQUIRE(m.depth.width == view.depth.width() && m.depth.height == view.depth.height())
      << m.image << ": depth map " << m.depth.width << "x" << m.depth.height
      << " does not match the model view " << view.depth.width() << "x" << view.depth.height();
  KeyFrameChange change;
  change.image = m.image;
  change.buildings = ModelBuildingEvidence(model, view, m, options);
  change.new_buildings = NewBuildingCandidates(model, view, m, options);
  return change;
}

int ChangeSummary::Count(ChangeLabel label) const {
  int n = 0;
  for (const FusedBuilding& b : buildings) n += b.label == label;
  if (label == ChangeLabel::kNew) n += static_cast<int>(new_buildings.size());
  return n;
}

}  // namespace skysweep::change
