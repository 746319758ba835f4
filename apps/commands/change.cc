// `skysweep change --run RUN_DIR --city-model city.obj|city.gml [--city-transform transform.json]`:
// change detection over a finished run folder (pipeline/change_run.h).
#include <CLI/CLI.hpp>
#include <iostream>

#include "commands/cli_parse.h"
#include "commands/commands.h"
#include "skysweep/pipeline/change_run.h"

namespace skysweep::apps {

int RunChangeCommand(int argc, char** argv) {
  pipeline::ChangeRunOptions o;
  CLI::App app(
      "Label the buildings of a city model unchanged / demolished / height_changed / new from the "
      "depth of an existing `skysweep run` folder (writes change.json, change.png per key-frame "
      "and changes.json). A run with --city-model does the same and adds the model's boxes to "
      "the RoIs.",
      "skysweep change");
  app.add_option("--run", o.run_dir, "output folder of skysweep run")->required();
  app.add_option("--city-model", o.city_model, "city model (.obj, one group per building, or .gml)")
      ->required();
  app.add_option("--city-transform", o.city_transform,
                 "transform.json registering the model to the run's sparse model");
  app.add_option("--change-min-lod", o.change.min_lod_m, "smallest height change reported, metres")
      ->capture_default_str();
  app.add_flag("--refine-registration", o.refine_registration,
               "refine the transform first (point-to-plane ICP on the buildings that look "
               "unchanged); writes RUN/transform_refined.json");
  if (const int code = ParseCommandLine(app, argc, argv, "change"); code >= 0) return code;
  // The fields of ChangeRunOptions as the flags above.
  const FieldFlags flags = {{"run_dir", "--run"},
                            {"city_model", "--city-model"},
                            {"city_transform", "--city-transform"},
                            {"change.min_lod_m", "--change-min-lod"},
                            {"refine_registration", "--refine-registration"}};
  const change::ChangeSummary s =
      WithFlagNames(flags, [&] { return pipeline::AnalyseRunFolder(o); });
  using change::ChangeLabel;
  std::cout << "changes: " << s.Count(ChangeLabel::kUnchanged) << " unchanged, "
            << s.Count(ChangeLabel::kDemolished) << " demolished, "
            << s.Count(ChangeLabel::kHeightChanged) << " height changed, "
            << s.Count(ChangeLabel::kNew) << " new, " << s.Count(ChangeLabel::kUnobserved)
            << " unobserved -> " << o.run_dir << "/changes.json\n";
  return 0;
}

}  // namespace skysweep::apps
