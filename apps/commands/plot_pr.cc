// `skysweep plot-pr --curve LABEL=pr_curve.csv [--curve ...] --out fig.png [--title T]`: several
// precision-recall curves (the pr_curve.csv files of eval-detect) in one plot, AP50 in the legend.
#include <CLI/CLI.hpp>
#include <fstream>
#include <iostream>
#include <sstream>

#include "commands/cli_parse.h"
#include "commands/commands.h"
#include "skysweep/core/error.h"
#include "skysweep/detect/detection_eval.h"
#include "skysweep/detect/training.h"
#include "skysweep/io/image_io.h"

namespace skysweep::apps {

int RunPlotPrCommand(int argc, char** argv) {
  std::vector<std::string> curves;
  std::string out, title = "precision-recall at IoU 0.5";
  int width = 640, height = 480;
  CLI::App app("Plot several precision-recall curves (eval-detect's pr_curve.csv) in one PNG.",
               "skysweep plot-pr");
  app.add_option("--curve", curves, "LABEL=path/to/pr_curve.csv (repeat, at most 8)")->required();
  app.add_option("--out", out, "output PNG")->required();
  app.add_option("--title", title, "plot title");
  app.add_option("--width", width, "image width in pixels")->check(CLI::Range(320, 4096));
  app.add_option("--height", height, "image height in pixels")->check(CLI::Range(240, 4096));
  if (const int code = ParseCommandLine(app, argc, argv, "plot-pr"); code >= 0) return code;

  std::vector<detect::PrSeries> series;
  for (const std::string& c : curves) {
    const std::size_t eq = c.find('=');
    SKYSWEEP_REQUIRE(eq != std::string::npos && eq > 0 && eq + 1 < c.size())
        << "--curve '" << c << "': expected LABEL=path/to/pr_curve.csv";
    const std::string path = c.substr(eq + 1);
    series.push_back(
        detect::PrSeries{c.substr(0, eq), detect::PrCurveFromCsv(ReadFileToString(path), path)});
  }
  const ImageU8 plot = detect::DrawPrCurves(series, title, width, height);
  WriteImage(out, plot.view());
  std::cout << "wrote " << out << " (" << series.size() << " curves)\n";
  return 0;
}

}  // namespace skysweep::apps
