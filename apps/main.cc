// skysweep: building-aware selective depth estimation from oblique aerial image sequences.
// One binary, one table of subcommands; `skysweep --help` is generated from the table.
#include <cstring>
#include <iostream>
#include <string>
#include <string_view>

#include "commands/commands.h"
#include "skysweep/core/allocator.h"
#include "skysweep/core/error.h"

namespace {

struct Command {
  const char* name;
  const char* summary;
  int (*run)(int argc, char** argv);
};

// The one table of subcommands (keep in the order a user meets them).
constexpr Command kCommands[] = {
    {"info", "summarise a sparse model and its images, report inconsistencies",
     skysweep::apps::RunInfoCommand},
    {"import", "import a data set (strecha) as a COLMAP text model, or pretrained TF.js weights",
     skysweep::apps::RunImportCommand},
    {"synth",
     "synthetic oblique aerial scenes with exact depth, masks and COCO boxes "
     "(views|flight|dataset)",
     skysweep::apps::RunSynthCommand},
    {"depth", "selective multi-view depth of one reference image (plane sweep + SGM)",
     skysweep::apps::RunDepthCommand},
    {"train", "train the Faster R-CNN building detector from a JSON config",
     skysweep::apps::RunTrainCommand},
    {"eval-detect", "evaluate a detector model: AP50, COCO AP, PR curve",
     skysweep::apps::RunEvalDetectCommand},
    {"detect", "detect buildings in an image -> RoI JSON (+ overlay)",
     skysweep::apps::RunDetectCommand},
    {"plot-pr", "several precision-recall curves (eval-detect output) in one plot",
     skysweep::apps::RunPlotPrCommand},
    {"run", "the end-to-end job: detect buildings and estimate selective depth for a sequence",
     skysweep::apps::RunRunCommand},
    {"change", "label a city model's buildings (unchanged / demolished / height / new) from a run",
     skysweep::apps::RunChangeCommand},
};

void PrintUsage(std::ostream& os) {
  os << "skysweep - building-aware selective depth from oblique aerial image sequences\n\n"
        "usage: skysweep <command> [options]    (skysweep <command> --help for its options)\n\n"
        "commands:\n";
  for (const Command& c : kCommands) {
    os << "  " << c.name;
    for (std::size_t i = std::strlen(c.name); i < 14; ++i) os << ' ';
    os << c.summary << '\n';
  }
}

}  // namespace

int main(int argc, char** argv) {
  skysweep::TuneAllocator();  // before the first large allocation (core/allocator.h)
  if (argc < 2) {
    PrintUsage(std::cerr);
    return 2;
  }
  const std::string_view name = argv[1];
  if (name == "--help" || name == "-h" || name == "help") {
    PrintUsage(std::cout);
    return 0;
  }
  if (name == "--version") {
#ifdef SKYSWEEP_WITH_TORCH
    std::cout << "skysweep 0.1.0 (detector: libtorch)\n";
#else
    std::cout << "skysweep 0.1.0 (detector: not built)\n";
#endif
    return 0;
  }
  for (const Command& c : kCommands) {
    if (name == c.name) {
      try {
        return c.run(argc - 1, argv + 1);
      } catch (const skysweep::Error& e) {
        std::cerr << "skysweep " << c.name << ": error: " << e.what() << '\n';
        return 1;
      } catch (const std::exception& e) {
        std::cerr << "skysweep " << c.name << ": error: " << e.what() << '\n';
        return 1;
      }
    }
  }
  std::cerr << "skysweep: unknown command '" << name << "'\n\n";
  PrintUsage(std::cerr);
  return 2;
}
