// Change detection against a city model: per building, is it unchanged, demolished, new, or
// changed in height (by how much), from the building depth of each key-frame, fused over the
// sequence.
//
// Per key-frame:
//   1. RenderModel: the model's z-depth and building index at the depth map's pixel centres
//      (the depth engine's convention), only for buildings in the frustum.
//   2. ModelGuidedRois: the projected box of every visible model building (widened by how far a
//      raised roof would move in the image), so a building that is gone or lower still gets depth.
//   3. AnalyseKeyFrame: per visible model building, the measured points (of the box where it is
//      or would be seen raised) whose plan position lies inside its footprint, at least
//      footprint_margin_m from its walls, compared with the model's roof above the same plan
//      position, in the model frame (DSM differencing: an oblique view's facades stay out, a
//      raised roof is measured where it now is):
//        - gone_share: points at ground level (within ground_tolerance_m of its ground);
//        - dh: half-sample mode of (measured - model roof) height, with a level of detection
//          (95 %) from its spread (1.4826 MAD) or the plane sweep's depth step (sigma_z = z^2 *
//          inverse-depth step, as height along the ray), over the independent samples
//          (points / correlation_pixels), floored at min_lod_m, as in M3C2;
//      and per detector mask with (almost) no model building under it, its points higher than
//      new_min_height_m above the model's ground, binned in 1 m cells of the model plan.
//   Labels: demolished (gone_share >= demolished_share), height_changed (|dh| > lod),
//   unchanged, unobserved (too few measured pixels); new (area >= new_min_area_m2).
// Over the sequence, ChangeFusion combines each building's key-frames (pixel-weighted ground
// share, inverse-variance weighted dh) and labels the fused evidence with the same rules, so one
// bad key-frame does not flip a label; new buildings seen in several key-frames are merged by
// their plan cells. Probabilities are calibrated heuristics (logistic in the margins to the
// thresholds), not posteriors.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "skysweep/change/city_model.h"
#include "skysweep/core/camera.h"
#include "skysweep/core/error.h"
#include "skysweep/core/image.h"
#include "skysweep/core/roi.h"

namespace skysweep::change {

struct ChangeOptions {
  // A measured point at most this high above its building's ground counts as ground, metres.
  double ground_tolerance_m = 1.5;
  // Share of a building's measured pixels at ground level (gone_share) from which it is
  // demolished, (0, 1].
  double demolished_share = 0.6;
  // Floor of the level of detection of a height change, metres (systematic errors of matching
  // and registration the sweep's step does not show), > 0.
  double min_lod_m = 1.0;
  // Pixels per independent depth sample (SGM and the 3x3 median correlate neighbours), >= 1.
  double correlation_pixels = 25.0;
  // Fewer measured points inside the footprint -> unobserved, >= 1.
  int min_pixels = 40;
  // Pixels whose matching confidence (the depth engine's relative cost margin) is below this are
  // not compared: on textureless roofs SGM fills in a smooth guess, [0, 1).
  double min_confidence = 0.1;
  // true: compare in plan (DSM differencing of the measured points inside the footprint); false:
  // along the rays of the model's roof pixels.
  bool compare_in_plan = true;
  // Measured points compared lie at least this far inside the building's footprint (plan), m:
  // keeps wall points (and depth smeared across the outline) out, [0, 50).
  double footprint_margin_m = 1.0;
  // New buildings: at least this high above the model's ground (m) and this large (m^2), and at
  // most this share of the mask on model buildings.
  double new_min_height_m = 2.5;
  double new_min_area_m2 = 25.0;
  double new_max_model_overlap = 0.3;
  // Model-guided RoIs: boxes cover where a roof raised by this much would be seen (m), >= 0.
  double max_height_change_m = 8.0;
  int num_threads = 0;

  FieldError Validate() const;  // empty when valid, else the first field at fault
};
void to_json(nlohmann::json& j, const ChangeOptions& o);
void from_json(const nlohmann::json& j, ChangeOptions& o);

enum class ChangeLabel : std::uint8_t {
  kUnchanged,
  kDemolished,
  kHeightChanged,
  kNew,
  kUnobserved
};
const char* ToString(ChangeLabel label);

// The model seen by one camera.
struct ModelView {
  Camera camera;
  ImageF32 depth;  // z-depth of the nearest model surface, 0 = no building
  ImageF32 up;     // up component (model z) of that surface's normal: roofs ~1, walls ~0
  std::vector<std::int32_t> building;  // per pixel (row-major): building index, -1 = none
  struct Visible {
    int building = -1;  // index into CityModel::buildings
    long long pixels = 0;
    int x0 = 0, y0 = 0, x1 = 0, y1 = 0;  // [x0, x1) x [y0, y1) of its visible pixels
  };
  std::vector<Visible> visible;  // sorted by building index
  int num_culled_in = 0;         // buildings inside the frustum (rendered)

  std::int32_t BuildingAt(int x, int y) const {
    return building[static_cast<std::size_t>(y) * depth.width() + x];
  }
};

ModelView RenderModel(const CityModel& model, const Camera& camera, int num_threads = 0);

// One box per visible model building (label "city model", in the pixels of a width x height
// image of the view), widened towards where a roof raised by max_height_change_m would appear.
// Buildings with fewer than min_pixels visible pixels get none.
std::vector<Roi> ModelGuidedRois(const CityModel& model, const ModelView& view, int width,
                                 int height, const ChangeOptions& options);
// `detected` plus the model boxes that no detected box already contains (>= 90 % of its area).
std::vector<Roi> AddModelGuidedRois(const std::vector<Roi>& detected,
                                    const std::vector<Roi>& model_rois);

// One model building in one key-frame.
struct BuildingEvidence {
  int building = -1;  // index into CityModel::buildings
  std::string id;
  long long model_pixels = 0;     // visible pixels of the model building
  long long measured_pixels = 0;  // measured points inside its footprint (confident ones)
  long long roof_pixels = 0;      // the model's roof pixels in view (a height change needs them)
  // Measured pixels whose surface lies at ground level / measured pixels.
  double gone_share = 0;
  double dh = 0;                 // mode of measured - model roof height, m
  double model_roof_height = 0;  // the model's roof above its ground where compared, m
  double dh_spread = 0;          // 1.4826 * MAD of it, m
  double sigma_step = 0;         // median height error of one plane step, m
  double sigma_dh = 0;           // standard error of dh, m
  double lod = 0;                // level of detection (95 %), m
  ChangeLabel label = ChangeLabel::kUnobserved;
  double probability = 0;  // of the label
};

// A detector mask over no model building, higher than the ground: a new-building candidate.
struct NewBuildingEvidence {
  int roi = -1;                        // index of the detector box
  std::vector<Eigen::Vector2i> cells;  // 1 m cells of the model plan (x, y), sorted
  double height = 0;                   // 90th percentile height above ground, m
  double ground_z = 0;                 // model ground under it (model frame)
  long long pixels = 0;                // elevated measured pixels
  double probability = 0;
  double area_m2() const { return static_cast<double>(cells.size()); }
};

struct KeyFrameChange {
  std::string image;
  std::vector<BuildingEvidence> buildings;  // the visible model buildings
  std::vector<NewBuildingEvidence> new_buildings;
};

// Measurements of one key-frame: its depth (the depth map's own camera and pixels, 0 = none),
// the inverse-depth step of its plane sweep (1/m, the largest of its RoIs'), and the detector's
// boxes in the same pixels (outlines used as masks; boxes labelled "city model" are skipped).
struct KeyFrameMeasurement {
  std::string image;
  Camera camera;
  ImageView<const float> depth;
  ImageView<const float> confidence;  // the engine's (S2 - S1) / S2; empty = all confident
  double inverse_depth_step = 0;
  std::vector<Roi> rois;
};

KeyFrameChange AnalyseKeyFrame(const CityModel& model, const ModelView& view,
                               const KeyFrameMeasurement& measurement,
                               const ChangeOptions& options);

// A building's final label over the sequence.
struct FusedBuilding {
  int building = -1;
  std::string id;
  ChangeLabel label = ChangeLabel::kUnobserved;
  double probability = 0;
  double dh = 0, lod = 0, sigma_dh = 0, gone_share = 0;
  long long measured_pixels = 0, roof_pixels = 0;
  std::vector<std::string> key_frames;  // where it was measured
};

struct FusedNewBuilding {
  std::string id;  // "new-1", "new-2", ... in order of first sighting
  std::vector<Eigen::Vector2i> cells;
  std::vector<Eigen::Vector2d> footprint;  // convex outline, model file coordinates (x, y)
  double ground_z = 0;                     // model file coordinates
  double height = 0, area_m2 = 0, probability = 0;
  std::vector<std::string> key_frames;
};

struct ChangeSummary {
  std::vector<FusedBuilding> buildings;  // every model building, in model order
  std::vector<FusedNewBuilding> new_buildings;
  int Count(ChangeLabel label) const;
};

class ChangeFusion {
 public:
  ChangeFusion(const CityModel& model, const ChangeOptions& options);
  void Add(const KeyFrameChange& frame);
  ChangeSummary Result() const;
  // The evidence so far as bytes (core/state_bytes.h) and back, for a run that resumes: a fusion
  // restored from SaveState() continues exactly as the one that saved it (same model).
  std::string SaveState() const;
  void LoadState(std::string_view bytes, const std::string& source);

 private:
  struct Accumulator {
    long long measured = 0, roof = 0;
    double gone_weighted = 0;  // sum of gone_share * measured
    double roof_height_weighted = 0;
    double inv_var = 0, dh_weighted = 0, spread_weighted = 0, step_weighted = 0;
    std::vector<std::string> key_frames;
  };
  struct NewAccumulator {
    std::vector<Eigen::Vector2i> cells;
    double height_weighted = 0, ground_weighted = 0, probability_weighted = 0;
    long long pixels = 0;
    std::vector<std::string> key_frames;
  };
  const CityModel& model_;
  ChangeOptions options_;
  std::vector<Accumulator> acc_;
  std::vector<NewAccumulator> new_;
};

// Labels a building's (fused or per-frame) evidence: fills label and probability from
// measured_pixels, roof_pixels, gone_share, dh and lod.
void LabelEvidence(const ChangeOptions& options, BuildingEvidence* evidence);

nlohmann::json KeyFrameChangeToJson(const CityModel& model, const KeyFrameChange& change);
nlohmann::json ChangeSummaryToJson(const CityModel& model, const ChangeSummary& summary,
                                   const ChangeOptions& options);
// The labels over the reference image: model buildings by label (unchanged green, demolished red,
// raised orange, lowered blue, unobserved grey), new buildings magenta, with a legend.
ImageU8 DrawChangeOverlay(ImageView<const std::uint8_t> image, const ModelView& view,
                          const KeyFrameChange& change, const KeyFrameMeasurement& measurement);

}  // namespace skysweep::change
