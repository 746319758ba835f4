// Two-epoch towns for change detection: the town of a seed is the city model's epoch; an edit
// (demolished buildings, new ones, raised or lowered roofs) makes the epoch the flight sees.
// Labels are exact by construction. The model is written as OBJ (one `o` group per building) and
// CityGML (LoD2 multi-surfaces, or LoD1 prisms), at an offset origin as a real model at UTM
// coordinates would be, with the transform.json that registers it to the flight's frame.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <nlohmann/json_fwd.hpp>
#include <string>
#include <vector>

#include "skysweep/core/camera.h"
#include "skysweep/core/error.h"
#include "skysweep/synth/town.h"

namespace skysweep::synth {

struct TownChangeOptions {
  double demolished_share = 0.12;                 // of the buildings the flight sees, [0, 1]
  double height_changed_share = 0.3;              // of the buildings the flight sees, [0, 1]
  double min_abs_dh_m = 0.5, max_abs_dh_m = 6.0;  // |dh| uniform in [min, max], (0, 50]
  int new_buildings = 3;                          // added on free ground in view, [0, 100]
  // The written model: LoD1 prisms (flat roofs at mid-roof height) instead of the LoD2 meshes.
  bool lod1 = false;
  // Error of the written registration (transform.json): a translation of this length (m) in a
  // random direction and a rotation of this angle (deg) about a random axis, >= 0.
  double registration_error_m = 0.0;
  double registration_error_deg = 0.0;
  // Model file origin (added to every model vertex; the transform removes it again).
  Eigen::Vector3d origin{500000.0, 5400000.0, 100.0};

  FieldError Validate() const;
};
void to_json(nlohmann::json& j, const TownChangeOptions& o);
void from_json(const nlohmann::json& j, TownChangeOptions& o);

struct BuildingChangeTruth {
  std::string id;       // "b<instance>" (model buildings) or "n<k>" (new ones)
  std::string label;    // "unchanged" | "demolished" | "height_changed" | "new"
  double dh_m = 0;      // height_changed: roof height change (every roof point moves by it)
  double height_m = 0;  // new: height above ground
  std::vector<Eigen::Vector2d> footprint;  // new: corners in model file coordinates (x, y)
  std::uint16_t instance = 0;              // id in the edited town's masks (0: demolished)
  std::vector<std::string> frames;         // frames that see it (filled by the flight writer)
};

struct TownEdit {
  Town edited;                             // what the flight renders
  std::vector<BuildingChangeTruth> truth;  // every original building, then the new ones
};

// Edits `original` with the seed: picks among the buildings whose centre some camera sees.
TownEdit EditTown(const Town& original, const std::vector<Camera>& cameras,
                  const TownChangeOptions& options, std::uint64_t seed);

// The city model of `town` (the original epoch) in model file coordinates (+ options.origin).
void WriteCityModelObj(const Town& town, const TownChangeOptions& options, const std::string& path);
void WriteCityModelCityGml(const Town& town, const TownChangeOptions& options,
                           const std::string& path);
// transform.json registering the model to the town's frame (with the registration error).
void WriteTownTransform(const TownChangeOptions& options, std::uint64_t seed,
                        const std::string& path);
// changes_gt.json.
void WriteChangeTruth(const std::vector<BuildingChangeTruth>& truth, const std::string& path);

}  // namespace skysweep::synth
