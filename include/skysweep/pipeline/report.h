// Self-contained HTML run report (images embedded as base64 PNG), one row per key-frame:
// reference with detections | full-image depth (if computed) | selective depth, like Figure 5 of
// Ruf et al. (2018), followed by the run's figures.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "skysweep/core/image.h"

namespace skysweep {

struct ReportFrame {
  std::string name;
  ImageU8 detections;       // RGB reference with boxes drawn
  ImageU8 full_depth;       // RGB colourised full-image depth; empty when not computed
  ImageU8 selective_depth;  // RGB colourised selective depth
  std::vector<std::pair<std::string, std::string>> facts;  // label -> value, shown under the row
};

struct ReportOptions {
  std::string title = "skysweep run";
  int max_image_width = 640;  // images are downscaled (area) to at most this width in the report
};

// Renders the report as one HTML string.
std::string RenderHtmlReport(const std::vector<ReportFrame>& frames,
                             const std::vector<std::pair<std::string, std::string>>& totals,
                             const ReportOptions& options = {});

std::string Base64Encode(const std::string& bytes);
// PNG-encodes an RGB or gray image and returns a data: URI.
std::string PngDataUri(ImageView<const std::uint8_t> image, int max_width);

}  // namespace skysweep
