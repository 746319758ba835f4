// Change detection over an existing `skysweep run` folder (`skysweep change --run DIR`): each
// key-frame's depth.pfm (and confidence.pfm, rois.json) against a city model, with the cameras of
// the run's sparse model; writes change.json / change.png into each key-frame folder and
// OUT/changes.json, as a run with the city model would (change/change.h). The run's boxes are
// used as they are: without model-guided RoIs a building the detector did not box has no depth
// (unobserved), and depth.pfm is filtered by the building masks unless the run used
// --no-mask-filter.
#pragma once

#include <string>

#include "skysweep/change/change.h"
#include "skysweep/core/error.h"

namespace skysweep::pipeline {

struct ChangeRunOptions {
  std::string run_dir;         // a `skysweep run` output folder (summary.json, key-frame folders)
  std::string city_model;      // .obj / .gml
  std::string city_transform;  // transform.json; empty = the model is in the sequence's frame
  change::ChangeOptions change;
  // First pass, then point-to-plane ICP of the points of buildings that look unchanged against
  // the model (change/registration.h); the analysis runs again with the refined transform, which
  // is written to RUN/transform_refined.json (and its figures to changes.json "registration").
  bool refine_registration = false;
  FieldError Validate() const;  // empty when valid, else the first field at fault
};

// Throws InputError naming the file for a missing summary.json, key-frame folder or depth.pfm.
change::ChangeSummary AnalyseRunFolder(const ChangeRunOptions& options);

}  // namespace skysweep::pipeline
