#include "skysweep/pipeline/report.h"

#include <algorithm>
#include <sstream>

#include "fixed_format.h"

namespace skysweep {
namespace {

std::string HtmlEscape(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (char c : s) {
    switch (c) {
      case '&':
        out += "&amp;";
        break;
      case '<':
        out += "&lt;";
        break;
      case '>':
        out += "&gt;";
        break;
      case '"':
        out += "&quot;";
        break;
      default:
        out += c;
    }
  }
  return out;
}

void FactsTable(std::ostringstream& html,
                const std::vector<std::pair<std::string, std::string>>& facts) {
  html << "<table class=facts>";
  for (const auto& [k, v] : facts) {
    html << "<tr><td>" << HtmlEscape(k) << "</td><td>" << HtmlEscape(v) << "</td></tr>";
  }
  html << "</table>\n";
}

void Picture(std::ostringstream& html, const std::string& caption, const ReportImage& image,
             int width) {
  html << "<figure style=\"width:" << width << "px\"><figcaption>" << HtmlEscape(caption)
       << "</figcaption>";
  if (image.thumbnail.empty()) {
    html << "<div class=none>not computed</div>";
  } else {
    const std::string img = "<img loading=lazy src=\"" + HtmlEscape(image.thumbnail) + "\">";
    if (image.full_size.empty()) {
      html << img;
    } else {
      html << "<a href=\"" << HtmlEscape(image.full_size) << "\">" << img << "</a>";
    }
  }
  html << "</figure>";
}

std::string CssRgb(const std::array<std::uint8_t, 3>& c) {
  return "rgb(" + std::to_string(c[0]) + "," + std::to_string(c[1]) + "," + std::to_string(c[2]) +
         ")";
}

// A horizontal bar of the depth colour map with the depths (metres) at its ends and quarters.
void DepthColorBar(std::ostringstream& html, const std::vector<std::array<std::uint8_t, 3>>& colors,
                   double min_depth, double max_depth, int width) {
  if (colors.size() < 2 || !(max_depth > min_depth)) return;
  html << "<div class=cbar style=\"width:" << width << "px\"><div class=ramp style=\"background:"
       << "linear-gradient(to right";
  for (std::size_t i = 0; i < colors.size(); ++i) {
    html << "," << CssRgb(colors[i]) << " " << Fixed(100.0 * i / (colors.size() - 1), 1) << "%";
  }
  html << ")\"></div><div class=ticks>";
  for (int q = 0; q <= 4; ++q) {
    const double d = min_depth + (max_depth - min_depth) * q / 4;
    html << "<span>" << Fixed(d, d < 10 ? 2 : 1) << (q == 4 ? " m" : "") << "</span>";
  }
  html << "</div><div class=cap>depth (near = red, far = blue, black = none)</div></div>";
}

// Stable colours for the stages of the chart.
const char* StageColor(std::size_t i) {
  static constexpr const char* kColors[] = {"#4e79a7", "#f28e2b", "#e15759", "#76b7b2", "#59a14f",
                                            "#edc948", "#b07aa1", "#ff9da7", "#9c755f", "#bab0ac",
                                            "#2f4b7c", "#86bcb6", "#d37295", "#8cd17d"};
  return kColors[i % (sizeof(kColors) / sizeof(kColors[0]))];
}

// Stacked horizontal bars, one per key-frame: the time of each stage (ms), with a legend.
void StageChart(std::ostringstream& html, const std::vector<ReportFrame>& frames) {
  std::vector<std::string> stages;
  double longest = 0;
  for (const ReportFrame& f : frames) {
    double total = 0;
    for (const auto& [stage, ms] : f.stage_ms) {
      if (std::find(stages.begin(), stages.end(), stage) == stages.end()) stages.push_back(stage);
      total += ms;
    }
    longest = std::max(longest, total);
  }
  if (stages.empty() || !(longest > 0)) return;
  constexpr int kLabel = 150, kBars = 1000, kRow = 16, kAxis = 24;
  const int height = kAxis + kRow * static_cast<int>(frames.size()) + 4;
  html << "<h2>Time per key-frame</h2>\n<div class=legend>";
  for (std::size_t i = 0; i < stages.size(); ++i) {
    html << "<span><i style=\"background:" << StageColor(i) << "\"></i>" << HtmlEscape(stages[i])
         << "</span>";
  }
  html << "</div>\n<svg class=chart viewBox=\"0 0 " << kLabel + kBars + 60 << " " << height
       << "\" preserveAspectRatio=\"xMinYMin meet\" role=img>";
  const double px_per_ms = kBars / longest;
  for (int t = 0; t <= 4; ++t) {
    const double x = kLabel + kBars * t / 4.0;
    html << "<line x1=\"" << Fixed(x, 1) << "\" y1=\"" << kAxis - 4 << "\" x2=\"" << Fixed(x, 1)
         << "\" y2=\"" << height << "\" stroke=\"#ccc\"/><text x=\"" << Fixed(x, 1)
         << "\" y=\"14\" font-size=\"12\" text-anchor=\"middle\">" << Fixed(longest * t / 4, 0)
         << (t == 4 ? " ms" : "") << "</text>";
  }
  for (std::size_t r = 0; r < frames.size(); ++r) {
    const int y = kAxis + kRow * static_cast<int>(r);
    html << "<text x=\"" << kLabel - 6 << "\" y=\"" << y + 12
         << "\" font-size=\"12\" text-anchor=\"end\">" << HtmlEscape(frames[r].name) << "</text>";
    double x = kLabel;
    for (const auto& [stage, ms] : frames[r].stage_ms) {
      const std::size_t i = std::find(stages.begin(), stages.end(), stage) - stages.begin();
      const double w = ms * px_per_ms;
      html << "<rect x=\"" << Fixed(x, 2) << "\" y=\"" << y + 2 << "\" width=\"" << Fixed(w, 2)
           << "\" height=\"" << kRow - 4 << "\" fill=\"" << StageColor(i) << "\"><title>"
           << HtmlEscape(frames[r].name + " " + stage + ": " + Fixed(ms, 1) + " ms")
           << "</title></rect>";
      x += w;
    }
    if (!frames[r].chart_tag.empty()) {
      html << "<text x=\"" << Fixed(x + 6, 1) << "\" y=\"" << y + 12 << "\" font-size=\"11\">"
           << HtmlEscape(frames[r].chart_tag) << "</text>";
    }
  }
  html << "</svg>\n";
}

}  // namespace

std::string RenderHtmlReport(const std::vector<ReportFrame>& frames,
                             const std::vector<std::pair<std::string, std::string>>& totals,
                             const ReportOptions& options) {
  const int w = options.thumbnail_width;
  std::ostringstream html;
  html << "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\">"
          "<meta name=viewport content=\"width=device-width\"><title>"
       << HtmlEscape(options.title)
       << "</title>\n<style>"
          "body{font-family:sans-serif;margin:1em auto;max-width:1240px;padding:0 8px;"
          "background:#fafafa;color:#222}"
          "h1{font-size:150%;overflow-wrap:anywhere}h2{font-size:115%;margin:1.2em 0 .4em}"
          ".facts{border-collapse:collapse}.facts td{padding:1px 8px;font-size:90%;"
          "vertical-align:top;overflow-wrap:anywhere}"
          ".row{display:flex;flex-wrap:wrap;gap:8px;align-items:flex-start}"
          "figure{margin:0}figcaption,.cap{font-size:85%;color:#444}"
          "img{display:block;width:100%;height:auto;background:#ddd}"
          ".none{color:#999;padding:2em 0}"
          ".cbar{margin-top:4px}.ramp{height:12px}"
          ".ticks{display:flex;justify-content:space-between;font-size:80%}"
          ".legend span{margin-right:12px;font-size:85%;white-space:nowrap}"
          ".legend i{display:inline-block;width:10px;height:10px;margin-right:4px}"
          ".chart{width:100%;height:auto;display:block}"
          "</style></head><body>\n";
  html << "<h1>" << HtmlEscape(options.title) << "</h1>\n";
  FactsTable(html, totals);
  StageChart(html, frames);
  for (const ReportTable& t : options.tables) {
    html << "<h2>" << HtmlEscape(t.title) << "</h2>\n";
    if (!t.note.empty()) html << "<p class=cap>" << HtmlEscape(t.note) << "</p>\n";
    html << "<table class=facts><tr>";
    for (const std::string& h : t.header) html << "<th>" << HtmlEscape(h) << "</th>";
    html << "</tr>\n";
    for (const auto& row : t.rows) {
      html << "<tr>";
      for (const std::string& c : row) html << "<td>" << HtmlEscape(c) << "</td>";
      html << "</tr>\n";
    }
    html << "</table>\n";
  }
  // A column that no key-frame has (full depth without the comparison, selective depth of a
  // full-image run) is left out rather than shown as "not computed" everywhere.
  const auto any = [&](ReportImage ReportFrame::*image) {
    return std::any_of(frames.begin(), frames.end(),
                       [&](const ReportFrame& f) { return !(f.*image).thumbnail.empty(); });
  };
  const bool show_full = any(&ReportFrame::full_depth);
  const bool show_selective = any(&ReportFrame::selective_depth);
  const bool show_change = any(&ReportFrame::change);
  for (const ReportFrame& f : frames) {
    html << "<h2>" << HtmlEscape(f.name) << "</h2>\n<div class=row>";
    Picture(html, "reference + detections", f.detections, w);
    if (show_full) Picture(html, "full-image depth", f.full_depth, w);
    if (show_selective) Picture(html, "selective depth (RoIs only)", f.selective_depth, w);
    if (show_change) Picture(html, "changes against the city model", f.change, w);
    html << "<div>";
    FactsTable(html, f.facts);
    DepthColorBar(html, options.depth_colors, f.min_depth, f.max_depth, w);
    html << "</div></div>\n";
  }
  html << "</body></html>\n";
  return html.str();
}

}  // namespace skysweep
