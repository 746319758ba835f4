// HTML run report (report.html in the output folder), one section per key-frame: thumbnails of
// the reference with detections | full-image depth (if computed) | selective depth, like Figure 5
// of Ruf et al. (2018), each linking to its full-size file in the key-frame folder, a depth colour
// bar in metres and the key-frame's figures; above them the run's figures and a chart of the
// per-stage time of every key-frame (inline SVG). The page itself holds no image data, so it
// stays small at hundreds of key-frames, and its layout fits a 1280 px wide window.
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace skysweep {

// One picture of a key-frame: paths relative to the report's folder; empty = not written.
struct ReportImage {
  std::string thumbnail;  // small JPEG shown in the page
  std::string full_size;  // the file the thumbnail links to (may be empty: no link)
};

struct ReportFrame {
  std::string name;
  ReportImage detections;               // reference with boxes drawn
  ReportImage full_depth;               // colourised full-image depth; empty when not computed
  ReportImage selective_depth;          // colourised selective depth
  ReportImage change;                   // change labels over the reference (with a city model)
  double min_depth = 0, max_depth = 0;  // metres: the colour range of both depth pictures
  std::vector<std::pair<std::string, double>> stage_ms;  // stage -> ms, drawn in the chart
  std::string chart_tag;  // written after the key-frame's bar (where its RoIs came from)
  std::vector<std::pair<std::string, std::string>> facts;  // label -> value, shown beside it
};

// A table shown after the time chart (the changes against a city model).
struct ReportTable {
  std::string title;
  std::string note;  // a line under the title (e.g. the legend)
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
};

struct ReportOptions {
  std::string title = "skysweep run";
  int thumbnail_width = 320;  // px the thumbnails are shown at (three fit 1280 px side by side)
  // The depth colour map sampled from near (first) to far (last), RGB; empty = no colour bar.
  std::vector<std::array<std::uint8_t, 3>> depth_colors;
  std::vector<ReportTable> tables;
};

// Renders the report as one HTML string.
std::string RenderHtmlReport(const std::vector<ReportFrame>& frames,
                             const std::vector<std::pair<std::string, std::string>>& totals,
                             const ReportOptions& options = {});

}  // namespace skysweep
