// Per-key-frame change evidence (model buildings and new-building candidates), the labelling rule
// shared by key-frames and the fused sequence, and the fusion.
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "lifted_box.h"
#include "skysweep/change/change.h"
#include "skysweep/core/error.h"
#include "skysweep/core/json_checked.h"
#include "skysweep/io/roi_mask.h"
#include "skysweep/synth/rasterizer.h"

namespace skysweep::change {

using ::skysweep::internal::JsonValue;
using ::skysweep::internal::RejectUnknownKeys;

// ---------------------------------------------------------------------------------------------
// Options and labels

FieldError ChangeOptions::Validate() const {
  if (!(ground_tolerance_m > 0 && ground_tolerance_m < 100))
    return InvalidField("ground_tolerance_m")
           << "= " << ground_tolerance_m << " must be in (0, 100)";
  if (!(demolished_share > 0 && demolished_share <= 1))
    return InvalidField("demolished_share") << "= " << demolished_share << " must be in (0, 1]";
  if (!(min_lod_m > 0 && min_lod_m < 100))
    return InvalidField("min_lod_m") << "= " << min_lod_m << " must be in (0, 100)";
  if (!(correlation_pixels >= 1 && correlation_pixels < 1e6))
    return InvalidField("correlation_pixels")
           << "= " << correlation_pixels << " must be in [1, 1e6)";
  if (!(min_confidence >= 0 && min_confidence < 1))
    return InvalidField("min_confidence") << "= " << min_confidence << " must be in [0, 1)";
  if (!(footprint_margin_m >= 0 && footprint_margin_m < 50))
    return InvalidField("footprint_margin_m")
           << "= " << footprint_margin_m << " must be in [0, 50)";
  if (min_pixels < 1) return InvalidField("min_pixels") << "= " << min_pixels << " must be >= 1";
  if (!(new_min_height_m > 0 && new_min_height_m < 1000))
    return InvalidField("new_min_height_m") << "= " << new_min_height_m << " must be in (0, 1000)";
  if (!(new_min_area_m2 > 0 && new_min_area_m2 < 1e7))
    return InvalidField("new_min_area_m2") << "= " << new_min_area_m2 << " must be in (0, 1e7)";
  if (!(new_max_model_overlap >= 0 && new_max_model_overlap <= 1))
    return InvalidField("new_max_model_overlap")
           << "= " << new_max_model_overlap << " must be in [0, 1]";
  if (!(max_height_change_m >= 0 && max_height_change_m < 1000))
    return InvalidField("max_height_change_m")
           << "= " << max_height_change_m << " must be in [0, 1000)";
  if (num_threads < 0) return InvalidField("num_threads") << "= " << num_threads << " must be >= 0";
  return {};
}

void to_json(nlohmann::json& j, const ChangeOptions& o) {
  j = nlohmann::json{{"ground_tolerance_m", o.ground_tolerance_m},
                     {"demolished_share", o.demolished_share},
                     {"min_lod_m", o.min_lod_m},
                     {"correlation_pixels", o.correlation_pixels},
                     {"min_pixels", o.min_pixels},
                     {"footprint_margin_m", o.footprint_margin_m},
                     {"min_confidence", o.min_confidence},
                     {"compare_in_plan", o.compare_in_plan},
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
  o.footprint_margin_m = JsonValue(j, "footprint_margin_m", d.footprint_margin_m);
  o.min_confidence = JsonValue(j, "min_confidence", d.min_confidence);
  o.compare_in_plan = JsonValue(j, "compare_in_plan", d.compare_in_plan);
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

// The roof's height difference: the densest value near the upper quartile (mean shift with a
// Gaussian kernel of `bandwidth`, started at the 75th percentile). Inside a footprint the roof
// is the highest surface; wall points that a depth error moved inside lie below it and pull a
// median down, but not the upper mode.
double RoofMode(std::vector<double> v, double bandwidth) {
  if (v.empty()) return 0.0;
  double mu = Quantile(v, 0.75);
  for (int it = 0; it < 50; ++it) {
    double sw = 0, swx = 0;
    for (double x : v) {
      const double d = (x - mu) / bandwidth;
      if (std::abs(d) > 4) continue;
      const double w = std::exp(-0.5 * d * d);
      sw += w;
      swx += w * x;
    }
    if (!(sw > 0)) break;
    const double next = swx / sw;
    if (std::abs(next - mu) < 1e-4) {
      mu = next;
      break;
    }
    mu = next;
  }
  return mu;
}

// Level of detection (95 %) of dh: its standard error (the larger of the pixels' spread and the
// sweep's step, over the independent samples) and the floor.
void SetLevelOfDetection(const ChangeOptions& o, BuildingEvidence* e) {
  const double n_eff = std::max(1.0, e->measured_pixels / o.correlation_pixels);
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
  // Demolished: most of the measured surface lies at ground level (slope 0.08 of share), or the
  // roof's mode does (what stands there now is lower than the ground tolerance).
  const bool roof_at_ground = e->roof_pixels >= o.min_pixels && e->model_roof_height > 0 &&
                              e->model_roof_height + e->dh <= o.ground_tolerance_m;
  const double p_demolished =
      roof_at_ground ? 0.95 : Logistic((e->gone_share - o.demolished_share) / 0.08);
  if (e->gone_share >= o.demolished_share || roof_at_ground) {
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

// A building's roof height over its plan: the highest model surface above each cell centre of a
// grid in the model frame (x, y), and the cells at least `margin` cells inside the footprint.
struct RoofGrid {
  double x0 = 0, y0 = 0, cell = 0.5;
  int nx = 0, ny = 0;
  std::vector<float> top;        // model-frame height of the roof, NaN = not the building
  std::vector<std::uint8_t> in;  // eroded footprint
  // The roof height at plan point p, or NaN when p is not inside the eroded footprint.
  double At(const Eigen::Vector2d& p) const {
    const int ix = static_cast<int>(std::floor((p.x() - x0) / cell));
    const int iy = static_cast<int>(std::floor((p.y() - y0) / cell));
    if (ix < 0 || iy < 0 || ix >= nx || iy >= ny || !in[iy * nx + ix])
      return std::numeric_limits<double>::quiet_NaN();
    return top[iy * nx + ix];
  }
};

RoofGrid MakeRoofGrid(const CityModel& model, const CityBuilding& b, double margin_m) {
  RoofGrid g;
  g.x0 = b.min_x - g.cell;
  g.y0 = b.min_y - g.cell;
  g.nx = static_cast<int>(std::ceil((b.max_x - b.min_x) / g.cell)) + 3;
  g.ny = static_cast<int>(std::ceil((b.max_y - b.min_y) / g.cell)) + 3;
  g.top.assign(static_cast<std::size_t>(g.nx) * g.ny, std::numeric_limits<float>::quiet_NaN());
  const CityTransform& t = model.transform;
  for (const Eigen::Vector3i& tri : b.triangles) {
    synth::internal::ScreenTriangle st;
    for (int k = 0; k < 3; ++k) {
      // Back to the model frame (origin removed): plan (x, y) in cells and the height.
      const Vector3d local =
          t.rotation.transpose() * (b.vertices[tri[k]] - t.translation) / t.scale;
      st.x[k] = (local.x() - g.x0) / g.cell;
      st.y[k] = (local.y() - g.y0) / g.cell;
      st.key[k] = local.z();
    }
    synth::internal::SetRowRange(&st, g.ny);
    synth::internal::RasterizeTriangle(st, 0, g.ny, g.nx, [&](int x, int y, double z) {
      float& cell = g.top[static_cast<std::size_t>(y) * g.nx + x];
      if (std::isnan(cell) || z > cell) cell = static_cast<float>(z);
    });
  }
  const int r = static_cast<int>(std::ceil(margin_m / g.cell));
  g.in.assign(g.top.size(), 0);
  for (int y = r; y + r < g.ny; ++y)
    for (int x = r; x + r < g.nx; ++x) {
      bool inside = true;
      for (int dy = -r; dy <= r && inside; ++dy)
        for (int dx = -r; dx <= r && inside; ++dx)
          inside = !std::isnan(g.top[static_cast<std::size_t>(y + dy) * g.nx + x + dx]);
      g.in[static_cast<std::size_t>(y) * g.nx + x] = inside;
    }
  return g;
}

// Along the rays of the model's roof pixels (away from outlines): the measured minus the model
// height of each pixel's two points. No plan shift from depth errors (on a sloped roof a point
// measured too far lands under a higher part of the roof), but a raised roof is partly seen as
// its new walls through the old roof's pixels (the roof mode keeps to the new roof).
void RayEvidence(const CityModel& model, const ModelView& view, const KeyFrameMeasurement& m,
                 const ChangeOptions& o, const ModelView::Visible& v, BuildingEvidence* e,
                 std::vector<double>* dh, std::vector<double>* step, long long* ground) {
  const PixelGeometry geo(view.camera);
  const Vector3d C = view.camera.C();
  const Vector3d up = model.transform.UpInSequence() / model.transform.scale;
  const int W = view.depth.width(), H = view.depth.height();
  const int b = v.building;
  auto interior = [&](int x, int y, bool roof) {
    if (x < 1 || y < 1 || x + 1 >= W || y + 1 >= H) return false;
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        if (view.BuildingAt(x + dx, y + dy) != b) return false;
        if (roof && view.up(x + dx, y + dy) < 0.5) return false;
      }
    return true;
  };
  for (int y = v.y0; y < v.y1; ++y) {
    for (int x = v.x0; x < v.x1; ++x) {
      if (view.BuildingAt(x, y) != b) continue;
      const double z = m.depth(x, y);
      if (!(z > 0)) continue;
      if (!m.confidence.empty() && m.confidence(x, y) < o.min_confidence) continue;
      if (!interior(x, y, false)) continue;
      ++e->measured_pixels;
      const Vector3d r = geo.Ray(x, y);
      const double h = up.dot(C + z * r - model.transform.translation);
      if (h - model.buildings[b].ground_z <= o.ground_tolerance_m) ++*ground;
      if (!interior(x, y, true)) continue;
      dh->push_back((z - view.depth(x, y)) * up.dot(r));
      step->push_back(z * z * m.inverse_depth_step * std::abs(up.dot(r)));
    }
  }
}

// Per visible model building: the measured points that fall inside its footprint (in plan, away
// from its walls), compared with the model's roof above the same plan position. Comparing in plan
// (as DSM differencing does) keeps an oblique view's facades out: a raised roof is measured where
// it now is, not through the old roof's pixels.
std::vector<BuildingEvidence> ModelBuildingEvidence(const CityModel& model, const ModelView& view,
                                                    const KeyFrameMeasurement& m,
                                                    const ChangeOptions& o) {
  const PixelGeometry geo(view.camera);
  const Vector3d C = view.camera.C();
  const Vector3d up = model.transform.UpInSequence() / model.transform.scale;
  std::vector<BuildingEvidence> out;
  for (const ModelView::Visible& v : view.visible) {
    const CityBuilding& building = model.buildings[v.building];
    BuildingEvidence e;
    e.building = v.building;
    e.id = building.id;
    e.model_pixels = v.pixels;
    std::vector<double> dh, step;
    long long ground = 0;
    double roof_height = 0;  // sum over the compared points of the model roof above ground
    internal::PixelBox box;  // empty: nothing to scan in plan
    RoofGrid grid;
    if (o.compare_in_plan) {
      grid = MakeRoofGrid(model, building, o.footprint_margin_m);
      box = internal::LiftedBox(model, view, v, o.max_height_change_m);
    } else {
      RayEvidence(model, view, m, o, v, &e, &dh, &step, &ground);
    }
    for (int y = box.y0; y < box.y1; ++y) {
      for (int x = box.x0; x < box.x1; ++x) {
        const double z = m.depth(x, y);
        if (!(z > 0)) continue;
        if (!m.confidence.empty() && m.confidence(x, y) < o.min_confidence) continue;
        const Vector3d r = geo.Ray(x, y);
        const Vector3d X = C + z * r;
        const double roof = grid.At(model.PlanOf(X));
        if (std::isnan(roof)) continue;
        const double h = up.dot(X - model.transform.translation);  // model frame height
        if (h > roof + o.max_height_change_m + o.ground_tolerance_m) continue;  // not this one
        ++e.measured_pixels;
        if (h - building.ground_z <= o.ground_tolerance_m) ++ground;
        dh.push_back(h - roof);
        roof_height += roof - building.ground_z;
        // One plane step in inverse depth at this depth, as height along the ray.
        step.push_back(z * z * m.inverse_depth_step * std::abs(up.dot(r)));
      }
    }
    // A height change needs the roof in view: count the model's roof pixels (normal within 60
    // degrees of up) that are not at the image border.
    for (int y = std::max(1, v.y0); y < std::min(v.y1, view.depth.height() - 1); ++y)
      for (int x = std::max(1, v.x0); x < std::min(v.x1, view.depth.width() - 1); ++x)
        e.roof_pixels += view.BuildingAt(x, y) == v.building && view.up(x, y) >= 0.5;
    e.gone_share = e.measured_pixels > 0 ? static_cast<double>(ground) / e.measured_pixels : 0;
    e.model_roof_height =
        o.compare_in_plan && !dh.empty() ? roof_height / dh.size() : building.height();
    // Spread about the median (the noise); the estimate itself is the roof's mode.
    e.sigma_step = MedianAndSpread(&step).first;
    e.dh_spread = MedianAndSpread(&dh).second;
    e.dh = RoofMode(dh, std::max({0.5, e.sigma_step, 0.5 * e.dh_spread}));
    SetLevelOfDetection(o, &e);
    LabelEvidence(o, &e);
    out.push_back(std::move(e));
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
  ThrowIfInvalid(options.Validate());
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
