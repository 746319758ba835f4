// `skysweep info --sparse DIR [--images DIR] [--strict]`: summary of a sparse model (cameras,
// image count, sequence order, image sizes) and its inconsistencies (warnings; errors with
// --strict).
#include <CLI/CLI.hpp>
#include <iostream>

#include "commands/cli_parse.h"
#include "commands/commands.h"
#include "skysweep/core/error.h"
#include "skysweep/io/model_info.h"

namespace skysweep::apps {
int RunInfoCommand(int argc, char** argv) {
  ModelInfoOptions options;
  bool strict = false;
  CLI::App app("Summarise a sparse model and its images; report inconsistencies.", "skysweep info");
  app.add_option("--sparse", options.sparse_dir, "COLMAP model folder (text or binary)")
      ->required();
  app.add_option("--images", options.images_dir,
                 "folder with the image files named in the model (checks presence and size)");
  app.add_flag("--strict", strict, "treat inconsistencies as an error (exit 1)");
  if (const int code = ParseCommandLine(app, argc, argv, "info"); code >= 0) return code;

  const ModelInfo info = InspectSparseModel(options);
  std::cout << FormatModelInfo(info) << std::flush;
  if (strict && !info.inconsistencies.empty()) {
    SKYSWEEP_FAIL() << info.inconsistencies.size()
                    << " inconsistencies (--strict); first: " << info.inconsistencies.front();
  }
  return 0;
}

}  // namespace skysweep::apps
