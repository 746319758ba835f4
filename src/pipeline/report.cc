#include "skysweep/pipeline/report.h"

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "skysweep/core/error.h"
#include "io/opencv_image.h"

namespace skysweep {
namespace {

std::string HtmlEscape(const std::string& s) {
  std::string out;
  out.reserve(s.size());
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

void ImageCell(std::ostringstream& html, const std::string& caption, const ImageU8& image,
               int max_width) {
  html << "<td><div class=cap>" << HtmlEscape(caption) << "</div>";
  if (image.empty()) {
    html << "<div class=none>not computed</div>";
  } else {
    html << "<img src=\"" << PngDataUri(image.view(), max_width) << "\">";
  }
  html << "</td>";
}

}  // namespace

std::string Base64Encode(const std::string& bytes) {
  static constexpr char kTable[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const unsigned v = (static_cast<unsigned char>(bytes[i]) << 16) |
                       (static_cast<unsigned char>(bytes[i + 1]) << 8) |
                       static_cast<unsigned char>(bytes[i + 2]);
    out += kTable[(v >> 18) & 63];
    out += kTable[(v >> 12) & 63];
    out += kTable[(v >> 6) & 63];
    out += kTable[v & 63];
  }
  const std::size_t rest = bytes.size() - i;
  if (rest > 0) {
    unsigned v = static_cast<unsigned char>(bytes[i]) << 16;
    if (rest == 2) v |= static_cast<unsigned char>(bytes[i + 1]) << 8;
    out += kTable[(v >> 18) & 63];
    out += kTable[(v >> 12) & 63];
    out += rest == 2 ? kTable[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

std::string PngDataUri(ImageView<const std::uint8_t> image, int max_width) {
  SKYSWEEP_CHECK(image.channels == 1 || image.channels == 3) << "channels " << image.channels;
  cv::Mat mat = AsMat(image);
  cv::Mat bgr;
  if (image.channels == 3) {
    cv::cvtColor(mat, bgr, cv::COLOR_RGB2BGR);
  } else {
    bgr = mat;
  }
  if (max_width > 0 && bgr.cols > max_width) {
    const double f = static_cast<double>(max_width) / bgr.cols;
    cv::Mat small;
    cv::resize(bgr, small, cv::Size(), f, f, cv::INTER_AREA);
    bgr = small;
  }
  std::vector<uchar> png;
  SKYSWEEP_CHECK(cv::imencode(".png", bgr, png)) << "PNG encoding failed";
  return "data:image/png;base64," + Base64Encode(std::string(png.begin(), png.end()));
}

std::string RenderHtmlReport(const std::vector<ReportFrame>& frames,
                             const std::vector<std::pair<std::string, std::string>>& totals,
                             const ReportOptions& options) {
  std::ostringstream html;
  html << "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>" << HtmlEscape(options.title)
       << "</title>\n<style>body{font-family:sans-serif;margin:1em;background:#fafafa}"
          "table{border-collapse:collapse}td{vertical-align:top;padding:4px}"
          "img{max-width:"
       << options.max_image_width
       << "px;display:block}.cap{font-size:90%;color:#333}.none{color:#999;padding:2em}"
          ".facts td{padding:1px 8px;font-size:90%}h2{margin-top:1.2em}</style></head><body>\n";
  html << "<h1>" << HtmlEscape(options.title) << "</h1>\n";
  html << "<table class=facts>";
  for (const auto& [k, v] : totals) {
    html << "<tr><td>" << HtmlEscape(k) << "</td><td>" << HtmlEscape(v) << "</td></tr>";
  }
  html << "</table>\n";
  html << "<p>Depth colours: red = near, blue = far, black = no depth (outside the RoIs or invalid)."
          "</p>\n";
  for (const ReportFrame& f : frames) {
    html << "<h2>" << HtmlEscape(f.name) << "</h2>\n<table><tr>";
    ImageCell(html, "reference + detections", f.detections, options.max_image_width);
    ImageCell(html, "full-image depth", f.full_depth, options.max_image_width);
    ImageCell(html, "selective depth (RoIs only)", f.selective_depth, options.max_image_width);
    html << "</tr></table>\n<table class=facts>";
    for (const auto& [k, v] : f.facts) {
      html << "<tr><td>" << HtmlEscape(k) << "</td><td>" << HtmlEscape(v) << "</td></tr>";
    }
    html << "</table>\n";
  }
  html << "</body></html>\n";
  return html.str();
}

}  // namespace skysweep
