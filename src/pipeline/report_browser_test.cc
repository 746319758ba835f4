// The run report in a real browser: a three-key-frame run at 960x540 with selective and
// full-image depth, opened in headless Chromium at 1280x900. The screenshot must show the page
// (not blank) and the page must not scroll sideways. Skips when `chromium` is not installed.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <regex>
#include <sstream>
#include <string>

#include "skysweep/io/image_io.h"
#include "skysweep/io/roi_json.h"
#include "skysweep/pipeline/pipeline.h"
#include "skysweep/synth/synth.h"
#include "test_roi_files.h"

namespace skysweep::pipeline {
namespace {

namespace fs = std::filesystem;

constexpr const char* kChromium =
    "chromium --headless --no-sandbox --disable-gpu "
    "--hide-scrollbars=false --window-size=1280,900 ";

bool HaveChromium() { return std::system("command -v chromium >/dev/null 2>&1") == 0; }

// Standard output of `command` (stderr dropped).
std::string CommandOutput(const std::string& command) {
  std::string out;
  FILE* pipe = ::popen((command + " 2>/dev/null").c_str(), "r");
  if (pipe == nullptr) return out;
  std::array<char, 4096> buf;
  while (std::size_t n = std::fread(buf.data(), 1, buf.size(), pipe)) out.append(buf.data(), n);
  ::pclose(pipe);
  return out;
}

// A run with RoIs from the ground-truth boxes and the full-image comparison: all three columns.
fs::path RunSmallSequence(const fs::path& root) {
  synth::FlightOptions fo;
  fo.frames = 7;
  fo.width = 960;
  fo.height = 540;
  const std::vector<synth::RenderedFrame> frames =
      pipeline::test_support::WriteTestFlight(fo, 3, root / "flight");
  pipeline::test_support::WriteGroundTruthRoiFiles(frames, root / "rois", 0.9f);
  RunOptions o;
  o.sparse_dir = (root / "flight" / "sparse").string();
  o.images_dir = (root / "flight" / "images").string();
  o.out_dir = (root / "run").string();
  o.rois_dir = (root / "rois").string();
  o.compare_full = true;
  o.depth.scale = 0.5;
  o.depth.plane_sets[0].num_planes = 64;
  o.num_threads = 2;
  const RunSummary s = RunPipeline(o);
  EXPECT_EQ(s.key_frames.size(), 3u);
  return root / "run" / "report.html";
}

TEST(ReportBrowserTest, FitsA1280PxWindowAndIsNotBlank) {
  if (!HaveChromium()) GTEST_SKIP() << "chromium is not installed";
  const fs::path root =
      fs::temp_directory_path() / ("skysweep_report_browser_" + std::to_string(::getpid()));
  fs::remove_all(root);
  fs::create_directories(root);
  const fs::path report = RunSmallSequence(root);
  ASSERT_TRUE(fs::is_regular_file(report));
  EXPECT_LT(fs::file_size(report), 64 * 1024) << "the page should hold no image data";

  // Screenshot: mostly not the page background, and the thumbnails show pictures.
  const fs::path shot = root / "shot.png";
  CommandOutput(std::string(kChromium) + "--screenshot=" + shot.string() + " file://" +
                report.string());
  ASSERT_TRUE(fs::is_regular_file(shot)) << "chromium wrote no screenshot";
  const ImageU8 image = ReadImageRgb(shot.string());
  EXPECT_EQ(image.width(), 1280);
  long long not_background = 0, colourful = 0;
  for (int y = 0; y < image.height(); ++y) {
    for (int x = 0; x < image.width(); ++x) {
      const int r = image(x, y, 0), g = image(x, y, 1), b = image(x, y, 2);
      if (std::abs(r - 0xfa) + std::abs(g - 0xfa) + std::abs(b - 0xfa) > 30) ++not_background;
      if (std::max({r, g, b}) - std::min({r, g, b}) > 60) ++colourful;
    }
  }
  const double pixels = static_cast<double>(image.width()) * image.height();
  EXPECT_GT(not_background / pixels, 0.15) << "screenshot is (nearly) blank";
  EXPECT_GT(colourful / pixels, 0.05) << "no depth pictures visible";

  // Horizontal overflow: a copy of the page that writes its scroll and client widths into the DOM.
  std::ifstream in(report);
  std::stringstream html;
  html << in.rdbuf();
  std::string probe = html.str();
  const std::string script =
      "<script>document.body.setAttribute('data-widths', document.documentElement.scrollWidth + "
      "'/' + document.documentElement.clientWidth);</script>";
  probe.insert(probe.rfind("</body>"), script);
  const fs::path probe_path = report.parent_path() / "report_probe.html";
  std::ofstream(probe_path) << probe;
  const std::string dom =
      CommandOutput(std::string(kChromium) + "--dump-dom file://" + probe_path.string());
  std::smatch m;
  ASSERT_TRUE(std::regex_search(dom, m, std::regex("data-widths=\"(\\d+)/(\\d+)\"")))
      << "no widths in the dumped DOM";
  const int scroll_width = std::stoi(m[1]), client_width = std::stoi(m[2]);
  std::cout << "report: scrollWidth " << scroll_width << ", clientWidth " << client_width << "\n";
  EXPECT_GT(client_width, 1200);
  EXPECT_LE(scroll_width, client_width) << "the report scrolls sideways in a 1280 px window";
  fs::remove_all(root);
}

}  // namespace
}  // namespace skysweep::pipeline
