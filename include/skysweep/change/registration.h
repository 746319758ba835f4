// Registration refinement of a city model against measured building points: robust
// point-to-plane ICP (Huber-weighted Gauss-Newton on the 6 rigid degrees of freedom), using only
// the points of buildings that look unchanged, so that real changes do not pull the model.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "skysweep/change/change.h"
#include "skysweep/change/city_model.h"
#include "skysweep/core/error.h"

namespace skysweep::change {

// A measured point (sequence frame) near a model building.
struct BuildingPoint {
  int building = -1;
  Vector3d point = Vector3d::Zero();
};

// The measured points of one key-frame near each visible model building: those whose plan
// position lies within `margin_m` of its footprint's bounds (walls and roof) and that stand at
// least 1.5 m above its ground, every `stride`-th depth pixel in both directions.
std::vector<BuildingPoint> BuildingPointsOfKeyFrame(const CityModel& model, const ModelView& view,
                                                    const KeyFrameMeasurement& measurement,
                                                    double margin_m = 2.0, int stride = 2);

struct RegistrationOptions {
  int iterations = 20;
  double huber_m = 0.3;         // residuals beyond this weigh 1 / |r|
  double max_distance_m = 3.0;  // points farther than this from their building are left out
  FieldError Validate() const;
};

struct RegistrationResult {
  CityTransform transform;  // the refined one
  int points = 0;           // points used in the last iteration
  // Median |point-to-plane residual| of the used points before and after.
  double median_before_m = 0, median_after_m = 0;
  // False when the Huber-optimal motion did not lower the median residual (a registration that
  // is right already, within the depth's own error): the given transform is kept.
  bool refined = true;
  Vector3d translation_change = Vector3d::Zero();  // of the model, sequence frame, metres
  double rotation_change_deg = 0;
};

// Refines model.transform so that the points lie on their buildings: minimises their Huber cost
// and keeps the result only when it lowers the median residual too. Throws InputError with
// fewer than 50 usable points.
RegistrationResult RefineRegistration(const CityModel& model,
                                      const std::vector<BuildingPoint>& points,
                                      const RegistrationOptions& options = {});

// The same buildings placed with another transform.
CityModel WithTransform(const CityModel& model, const CityTransform& transform);

// The buildings a first pass found unchanged or changed by less than `max_abs_dh` (a wrong
// registration makes unchanged buildings look changed by about its error): the ones whose points
// the refinement uses.
std::vector<bool> LooksUnchanged(const ChangeSummary& summary, double max_abs_dh = 2.0);

}  // namespace skysweep::change
