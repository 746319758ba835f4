// RoI lists as JSON, in the input image's pixel coordinates (see roi.h):
//   {"image": NAME, "width": W, "height": H,
//    "rois": [{"x0":..,"y0":..,"x1":..,"y1":..,"score":..,"label":"..",
//              "outline": [[[x, y], [x, y], ...], ...]}]}
// "outline" (optional) is the object's mask as polygons (roi.h; roi_mask.h rasterises them).
#pragma once

#include <string>
#include <vector>

#include "skysweep/core/image.h"
#include "skysweep/core/roi.h"

namespace skysweep {

struct RoiList {
  std::string image;
  int width = 0, height = 0;
  std::vector<Roi> rois;
};

// Validates the boxes against width/height (ValidateRois). Errors name the file and field.
RoiList ReadRoiJson(const std::string& path);
void WriteRoiJson(const std::string& path, const RoiList& list);  // atomic
std::string RoiListToJsonString(const RoiList& list);
RoiList RoiListFromJsonString(const std::string& text, const std::string& source_name);

// The image with boxes drawn (red; carried boxes blue), outlines (yellow) and "label #id score"
// text above each (RGB out; "#id" for boxes with a building_id).
ImageU8 DrawRoiOverlay(ImageView<const std::uint8_t> image, const std::vector<Roi>& rois);

}  // namespace skysweep
