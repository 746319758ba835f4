// RoI lists as JSON (nlohmann::json) and detection overlays (boxes + "label score" drawn with
// OpenCV), in the input image's continuous pixel coordinates (see roi.h).
#include "skysweep/io/roi_json.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <limits>
#include <nlohmann/json.hpp>
#include <opencv2/imgproc.hpp>
#include <sstream>

#include "opencv_image.h"
#include "skysweep/core/error.h"
#include "skysweep/io/image_io.h"

namespace skysweep {
namespace fs = std::filesystem;
using nlohmann::json;
namespace {

double RequireNumber(const json& obj, const char* key, const std::string& where) {
  const auto it = obj.find(key);
  SKYSWEEP_REQUIRE(it != obj.end()) << where << "." << key << " is missing";
  SKYSWEEP_REQUIRE(it->is_number())
      << where << "." << key << " must be a number, is " << it->type_name();
  return it->get<double>();
}

int RequireSize(const json& obj, const char* key, const std::string& source) {
  const auto it = obj.find(key);
  SKYSWEEP_REQUIRE(it != obj.end()) << source << ": field '" << key << "' is missing";
  SKYSWEEP_REQUIRE(it->is_number_integer() && it->get<long long>() > 0 &&
                   it->get<long long>() < (1LL << 30))
      << source << ": field '" << key << "' must be a positive integer";
  return it->get<int>();
}

json OutlineToJson(const std::vector<Polygon>& outline) {
  json polygons = json::array();
  for (const Polygon& polygon : outline) {
    json vertices = json::array();
    for (const auto& v : polygon) vertices.push_back({v[0], v[1]});
    polygons.push_back(std::move(vertices));
  }
  return polygons;
}

std::vector<Polygon> OutlineFromJson(const json& j, const std::string& where) {
  SKYSWEEP_REQUIRE(j.is_array()) << where << " must be an array of polygons";
  std::vector<Polygon> outline;
  for (std::size_t k = 0; k < j.size(); ++k) {
    const json& polygon = j[k];
    const std::string at = where + "[" + std::to_string(k) + "]";
    SKYSWEEP_REQUIRE(polygon.is_array()) << at << " must be an array of [x, y] vertices";
    Polygon p;
    for (const json& v : polygon) {
      SKYSWEEP_REQUIRE(v.is_array() && v.size() == 2 && v[0].is_number() && v[1].is_number())
          << at << ": a vertex is not [x, y] numbers";
      p.push_back({v[0].get<double>(), v[1].get<double>()});
    }
    outline.push_back(std::move(p));
  }
  return outline;
}

}  // namespace

std::string RoiListToJsonString(const RoiList& list) {
  json j;
  j["image"] = list.image;
  j["width"] = list.width;
  j["height"] = list.height;
  json rois = json::array();
  for (const Roi& r : list.rois) {
    json roi = {{"x0", r.x0},
                {"y0", r.y0},
                {"x1", r.x1},
                {"y1", r.y1},
                {"score", static_cast<double>(r.score)},
                {"label", r.label}};
    if (r.building_id > 0) roi["building_id"] = r.building_id;
    if (r.carried) roi["carried"] = true;
    if (!r.outline.empty()) roi["outline"] = OutlineToJson(r.outline);
    rois.push_back(std::move(roi));
  }
  j["rois"] = std::move(rois);
  return j.dump(2) + "\n";
}

RoiList RoiListFromJsonString(const std::string& text, const std::string& source_name) {
  json j;
  try {
    j = json::parse(text);
  } catch (const json::exception& e) {  // parse_error, or out_of_range for 1e999
    SKYSWEEP_FAIL() << source_name << ": invalid JSON (" << e.what() << ")";
  }
  SKYSWEEP_REQUIRE(j.is_object()) << source_name
                                  << ": expected a JSON object {\"image\", \"width\", "
                                     "\"height\", \"rois\"}";
  RoiList list;
  if (j.contains("image")) {
    SKYSWEEP_REQUIRE(j["image"].is_string()) << source_name << ": field 'image' must be a string";
    list.image = j["image"].get<std::string>();
  }
  list.width = RequireSize(j, "width", source_name);
  list.height = RequireSize(j, "height", source_name);
  const auto it = j.find("rois");
  SKYSWEEP_REQUIRE(it != j.end() && it->is_array())
      << source_name << ": field 'rois' is missing or not an array";
  for (std::size_t i = 0; i < it->size(); ++i) {
    const json& r = (*it)[i];
    const std::string where = source_name + ": rois[" + std::to_string(i) + "]";
    SKYSWEEP_REQUIRE(r.is_object()) << where << " must be an object";
    Roi roi;
    roi.x0 = RequireNumber(r, "x0", where);
    roi.y0 = RequireNumber(r, "y0", where);
    roi.x1 = RequireNumber(r, "x1", where);
    roi.y1 = RequireNumber(r, "y1", where);
    if (r.contains("score")) {
      // Range-checked in double: a cast of a value beyond float range is undefined.
      const double score = RequireNumber(r, "score", where);
      SKYSWEEP_REQUIRE(std::isfinite(score) && std::abs(score) <= std::numeric_limits<float>::max())
          << where << ".score " << score << " is not a finite float";
      roi.score = static_cast<float>(score);
    }
    if (r.contains("label")) {
      SKYSWEEP_REQUIRE(r["label"].is_string()) << where << ".label must be a string";
      roi.label = r["label"].get<std::string>();
    }
    if (r.contains("building_id")) {
      const json& id = r["building_id"];
      SKYSWEEP_REQUIRE(id.is_number_integer() && id.get<long long>() >= 0 &&
                       id.get<long long>() <= std::numeric_limits<int>::max())
          << where << ".building_id must be a non-negative integer";
      roi.building_id = id.get<int>();
    }
    if (r.contains("carried")) {
      SKYSWEEP_REQUIRE(r["carried"].is_boolean()) << where << ".carried must be true or false";
      roi.carried = r["carried"].get<bool>();
    }
    if (r.contains("outline")) roi.outline = OutlineFromJson(r["outline"], where + ".outline");
    list.rois.push_back(std::move(roi));
  }
  ValidateRois(list.rois, list.width, list.height, source_name);
  return list;
}

RoiList ReadRoiJson(const std::string& path) {
  return RoiListFromJsonString(ReadFileToString(path, "RoI file"), path);
}

void WriteRoiJson(const std::string& path, const RoiList& list) {
  SKYSWEEP_REQUIRE(list.width > 0 && list.height > 0)
      << path << ": RoI list has no image size (" << list.width << "x" << list.height << ")";
  ValidateRois(list.rois, list.width, list.height, path);
  const std::string text = RoiListToJsonString(list);
  WriteBytesAtomically(path, text);
}

ImageU8 DrawRoiOverlay(ImageView<const std::uint8_t> image, const std::vector<Roi>& rois) {
  SKYSWEEP_REQUIRE(!image.empty()) << "overlay: the image is empty";
  SKYSWEEP_REQUIRE(image.channels == 1 || image.channels == 3)
      << "overlay: image must be gray or RGB, has " << image.channels << " channels";
  cv::Mat rgb;
  if (image.channels == 1) {
    cv::cvtColor(AsMat(image), rgb, cv::COLOR_GRAY2RGB);
  } else {
    rgb = AsMat(image).clone();
  }
  const int size = std::min(image.width, image.height);
  const int thickness = std::max(1, static_cast<int>(std::lround(size / 400.0)));
  const double font_scale = std::max(0.4, size / 1500.0);
  const cv::Scalar detected_colour(255, 40, 40);  // R,G,B (the Mat is RGB)
  const cv::Scalar carried_colour(40, 120, 255);  // boxes carried from earlier key-frames: blue
  const cv::Scalar outline_colour(255, 230, 40);  // building outlines: yellow
  for (const Roi& roi : rois) {
    const PixelRect p = roi.CoveredPixels(image.width, image.height);
    if (p.empty()) continue;
    const cv::Scalar& box_colour = roi.carried ? carried_colour : detected_colour;
    cv::rectangle(rgb, cv::Point(p.x0, p.y0), cv::Point(p.x1 - 1, p.y1 - 1), box_colour, thickness);
    for (const Polygon& polygon : roi.outline) {
      std::vector<cv::Point> pts;
      for (const auto& v : polygon)
        pts.emplace_back(static_cast<int>(std::lround(std::clamp(v[0] - 0.5, -1.0, 1e6))),
                         static_cast<int>(std::lround(std::clamp(v[1] - 0.5, -1.0, 1e6))));
      cv::polylines(rgb, pts, true, outline_colour, thickness, cv::LINE_AA);
    }
    std::ostringstream text;
    text << roi.label;
    if (roi.building_id > 0) text << " #" << roi.building_id;
    text << " " << std::fixed << std::setprecision(2) << roi.score;
    int baseline = 0;
    const cv::Size ts =
        cv::getTextSize(text.str(), cv::FONT_HERSHEY_SIMPLEX, font_scale, thickness, &baseline);
    // Label above the box, or inside it when the box touches the top edge.
    int ty = p.y0 - baseline - thickness;
    if (ty - ts.height < 0) ty = std::min(p.y0 + ts.height + thickness, image.height - 1);
    const cv::Point org(std::clamp(p.x0, 0, std::max(0, image.width - ts.width)), ty);
    cv::rectangle(rgb, cv::Point(org.x, org.y - ts.height - 1),
                  cv::Point(org.x + ts.width, org.y + baseline), box_colour, cv::FILLED);
    cv::putText(rgb, text.str(), org, cv::FONT_HERSHEY_SIMPLEX, font_scale,
                cv::Scalar(255, 255, 255), thickness, cv::LINE_AA);
  }
  return ImageFromMatU8(rgb);
}

}  // namespace skysweep
