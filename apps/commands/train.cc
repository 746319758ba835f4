// `skysweep train --config cfg.json [--resume] [--threads N] [--iterations N]`: trains the
// Faster R-CNN building detector (detect/training.h); the config is TrainOptions as JSON.
#include <CLI/CLI.hpp>
#include <fstream>
#include <iostream>
#include <sstream>

#include "commands/cli_parse.h"
#include "commands/commands.h"
#include "skysweep/core/error.h"
#include "skysweep/detect/training.h"
#include "skysweep/io/image_io.h"
#include "skysweep/pipeline/detector_module.h"

namespace skysweep::apps {

int RunTrainCommand(int argc, char** argv) {
  std::string config_path;
  bool resume = false;
  int threads = 0, iterations = 0;
  double time_limit = -1;
  std::string init_model;
  CLI::App app(
      "Train the Faster R-CNN building detector from a JSON config (data sets, schedule, model).",
      "skysweep train");
  app.add_option("--config", config_path, "training config JSON (see docs/detector.md)")
      ->required();
  app.add_flag("--resume", resume, "continue from <work_dir>/checkpoint.pt when present");
  app.add_option("--threads", threads, "override num_threads (LibTorch intra-op threads)");
  app.add_option("--iterations", iterations, "override the total iteration count");
  app.add_option(
      "--init-model", init_model,
      "start from this model's weights (.skym or checkpoint.pt), fresh schedule: fine-tuning");
  app.add_option("--time-limit", time_limit,
                 "override time_limit_s (stop and save after this many seconds)");
  if (const int code = ParseCommandLine(app, argc, argv, "train"); code >= 0) return code;
  detect::TrainOptions options =
      detect::TrainOptions::FromJson(ReadFileToString(config_path, "training config"), config_path);
  if (resume) options.resume = true;
  if (threads > 0) options.num_threads = threads;
  if (iterations > 0) options.iterations = iterations;
  if (time_limit >= 0) options.time_limit_s = time_limit;
  if (!init_model.empty()) {
    options.init_model = init_model;
    ThrowIfInvalid(options.Validate(), config_path + " with --init-model");
  }
  const detect::TrainResult r = pipeline::TrainDetector(options);
  std::cout << "trained " << r.iterations_done << " iterations in " << r.seconds << " s"
            << (r.stopped_by_time_limit ? " (time limit)" : "")
            << "; model: " << options.output_model << '\n';
  return 0;
}

}  // namespace skysweep::apps
