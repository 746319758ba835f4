// Options of the depth engine: validation and JSON round trip (see depth_options.h).
#include "skysweep/depth/depth_options.h"

#include <cmath>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>

#include "skysweep/core/error.h"
#include "skysweep/core/json_checked.h"
#include "skysweep/depth/depth_engine.h"

namespace skysweep::depth {

using ::skysweep::internal::JsonGet;

int DepthOptions::TotalPlanes() const {
  int n = 0;
  for (const PlaneSet& s : plane_sets) n += s.num_planes;
  return n;
}

FieldError DepthOptions::Validate() const {
  if (!(scale > 0 && scale <= 1))
    return InvalidField("scale") << "= " << scale << " must be in (0, 1]";
  if (!(std::isfinite(min_depth) && min_depth > 0)) {
    return InvalidField("min_depth") << "= " << min_depth
                                     << " must be > 0 (set the depth range, or derive it from "
                                        "sparse points with DepthRangeFromPoints)";
  }
  if (!(std::isfinite(max_depth) && max_depth > min_depth)) {
    return InvalidField("max_depth")
           << "= " << max_depth << " must be finite and above min_depth = " << min_depth;
  }
  if (plane_sets.empty()) return {"plane_sets", "must not be empty"};
  if (!(census_prefilter_sigma >= 0 && census_prefilter_sigma <= 5)) {
    return InvalidField("census_prefilter_sigma")
           << "= " << census_prefilter_sigma << " must be in [0, 5]";
  }
  if (!(p1 >= 0 && p1 <= 1000)) return InvalidField("p1") << "= " << p1 << " must be in [0, 1000]";
  if (!(p2 >= p1 && p2 <= 1000)) {
    return InvalidField("p2") << "= " << p2 << " must be in [" << p1 << ", 1000] (P2 >= P1)";
  }
  if (!(lsd_min_length >= 0 && lsd_min_length <= 1e4)) {
    return InvalidField("lsd_min_length") << "= " << lsd_min_length << " must be in [0, 1e4]";
  }
  if (lsd_line_width < 1 || lsd_line_width > 9) {
    return InvalidField("lsd_line_width") << "= " << lsd_line_width << " must be in [1, 9]";
  }
  if (!(min_confidence >= 0 && min_confidence <= 1)) {
    return InvalidField("min_confidence") << "= " << min_confidence << " must be in [0, 1]";
  }
  if (roi_margin < 0 || roi_margin > 256) {
    return InvalidField("roi_margin") << "= " << roi_margin << " must be in [0, 256]";
  }
  if (matching_upsampling != 1 && matching_upsampling != 2) {
    return InvalidField("matching_upsampling") << "= " << matching_upsampling << " must be 1 or 2";
  }
  if (band_planes < 16 || band_planes > 512 || band_planes % 16 != 0) {
    return InvalidField("band_planes")
           << "= " << band_planes << " must be a multiple of 16 in [16, 512]";
  }
  if (max_band_planes < band_planes || max_band_planes > 512 || max_band_planes % 16 != 0) {
    return InvalidField("max_band_planes")
           << "= " << max_band_planes << " must be a multiple of 16 in [" << band_planes
           << ", 512] (not below band_planes)";
  }
  if (ambiguous_band_planes < 16 || ambiguous_band_planes > 512 ||
      ambiguous_band_planes % 16 != 0) {
    return InvalidField("ambiguous_band_planes")
           << "= " << ambiguous_band_planes << " must be a multiple of 16 in [16, 512]";
  }
  if (coarse_min_size < 0 || coarse_min_size > 4096) {
    return InvalidField("coarse_min_size") << "= " << coarse_min_size << " must be in [0, 4096]";
  }
  if (num_threads < 0 || num_threads > 256) {
    return InvalidField("num_threads") << "= " << num_threads << " must be in [0, 256]";
  }
  for (std::size_t i = 0; i < plane_sets.size(); ++i) {
    const PlaneSet& s = plane_sets[i];
    const std::string set = "plane_sets[" + std::to_string(i) + "]";
    if (s.num_planes < 2 || s.num_planes > 512) {
      return InvalidField(set + ".num_planes") << "= " << s.num_planes << " must be in [2, 512]";
    }
    const double norm = std::sqrt(s.normal[0] * s.normal[0] + s.normal[1] * s.normal[1] +
                                  s.normal[2] * s.normal[2]);
    if (!(norm > 1e-9) || !(s.normal[2] / norm < -0.05)) {
      return {set + ".normal", "must be non-zero with n_z / |n| < -0.05 (facing the camera)"};
    }
  }
  if (TotalPlanes() < 2 || TotalPlanes() > 1024) {
    return InvalidField("plane_sets")
           << "hold " << TotalPlanes() << " planes in all; the total must be in [2, 1024]";
  }
  return {};
}

void to_json(nlohmann::json& j, const PlaneSet& s) {
  j = nlohmann::json{{"normal", s.normal}, {"num_planes", s.num_planes}};
}

void from_json(const nlohmann::json& j, PlaneSet& s) {
  for (const auto& [key, value] : j.items()) {
    if (key == "normal") {
      s.normal = JsonGet<std::array<double, 3>>(value, "plane set option '" + key + "'");
    } else if (key == "num_planes") {
      s.num_planes = JsonGet<int>(value, "plane set option '" + key + "'");
    } else {
      SKYSWEEP_FAIL() << "unknown plane set option '" << key << "'";
    }
  }
}

void to_json(nlohmann::json& j, const DepthOptions& o) {
  j = nlohmann::json{{"scale", o.scale},
                     {"min_depth", o.min_depth},
                     {"max_depth", o.max_depth},
                     {"plane_sets", o.plane_sets},
                     {"census_prefilter_sigma", o.census_prefilter_sigma},
                     {"p1", o.p1},
                     {"p2", o.p2},
                     {"lsd_adaptive_p2", o.lsd_adaptive_p2},
                     {"lsd_min_length", o.lsd_min_length},
                     {"lsd_line_width", o.lsd_line_width},
                     {"roi_margin", o.roi_margin},
                     {"per_roi_planes", o.per_roi_planes},
                     {"roi_fine_step", o.roi_fine_step},
                     {"bilinear_sampling", o.bilinear_sampling},
                     {"matching_upsampling", o.matching_upsampling},
                     {"coarse_to_fine", o.coarse_to_fine},
                     {"band_planes", o.band_planes},
                     {"max_band_planes", o.max_band_planes},
                     {"ambiguous_band_planes", o.ambiguous_band_planes},
                     {"coarse_min_size", o.coarse_min_size},
                     {"refine", o.refine},
                     {"median", o.median},
                     {"min_confidence", o.min_confidence},
                     {"num_threads", o.num_threads},
                     {"use_simd", o.use_simd}};
}

const char* ToString(DepthQuality quality) {
  switch (quality) {
    case DepthQuality::kFast:
      return "fast";
    case DepthQuality::kBalanced:
      return "balanced";
    case DepthQuality::kAccurate:
      return "accurate";
  }
  return "balanced";
}

std::optional<DepthQuality> DepthQualityFromString(const std::string& name) {
  for (DepthQuality q : {DepthQuality::kFast, DepthQuality::kBalanced, DepthQuality::kAccurate}) {
    if (name == ToString(q)) return q;
  }
  return std::nullopt;
}

void ApplyQuality(DepthQuality quality, DepthOptions* options) {
  const bool accurate = quality == DepthQuality::kAccurate;
  options->plane_sets = {PlaneSet{{0, 0, -1}, quality == DepthQuality::kFast ? 64 : 128}};
  options->matching_upsampling = accurate ? 2 : 1;
  options->bilinear_sampling = accurate;
  // Coarse-to-fine: where the coarse winner is ambiguous the accurate band spans every plane.
  options->max_band_planes = accurate ? 128 : 64;
  options->ambiguous_band_planes = accurate ? 128 : 48;
}

void from_json(const nlohmann::json& j, DepthOptions& o) {
  SKYSWEEP_REQUIRE(j.is_object()) << "depth options must be a JSON object";
  if (const auto q = j.find("quality"); q != j.end()) {
    const std::optional<DepthQuality> quality =
        q->is_string() ? DepthQualityFromString(q->get<std::string>()) : std::nullopt;
    SKYSWEEP_REQUIRE(quality.has_value())
        << "depth option 'quality' must be \"fast\", \"balanced\" or \"accurate\", is "
        << q->dump();
    ApplyQuality(*quality, &o);
  }
  for (const auto& [key, v] : j.items()) {
    const std::string field = "depth option '" + key + "'";
    try {
      if (key == "quality")
        continue;  // applied first
      else if (key == "scale")
        o.scale = v.get<double>();
      else if (key == "min_depth")
        o.min_depth = v.get<double>();
      else if (key == "max_depth")
        o.max_depth = v.get<double>();
      else if (key == "plane_sets")
        o.plane_sets = v.get<std::vector<PlaneSet>>();
      else if (key == "census_prefilter_sigma")
        o.census_prefilter_sigma = v.get<double>();
      else if (key == "p1")
        o.p1 = v.get<double>();
      else if (key == "p2")
        o.p2 = v.get<double>();
      else if (key == "lsd_adaptive_p2")
        o.lsd_adaptive_p2 = v.get<bool>();
      else if (key == "lsd_min_length")
        o.lsd_min_length = v.get<double>();
      else if (key == "lsd_line_width")
        o.lsd_line_width = JsonGet<int>(v, field);
      else if (key == "roi_margin")
        o.roi_margin = JsonGet<int>(v, field);
      else if (key == "per_roi_planes")
        o.per_roi_planes = v.get<bool>();
      else if (key == "roi_fine_step")
        o.roi_fine_step = v.get<bool>();
      else if (key == "bilinear_sampling")
        o.bilinear_sampling = v.get<bool>();
      else if (key == "matching_upsampling")
        o.matching_upsampling = JsonGet<int>(v, field);
      else if (key == "coarse_to_fine")
        o.coarse_to_fine = v.get<bool>();
      else if (key == "band_planes")
        o.band_planes = JsonGet<int>(v, field);
      else if (key == "max_band_planes")
        o.max_band_planes = JsonGet<int>(v, field);
      else if (key == "ambiguous_band_planes")
        o.ambiguous_band_planes = JsonGet<int>(v, field);
      else if (key == "coarse_min_size")
        o.coarse_min_size = JsonGet<int>(v, field);
      else if (key == "refine")
        o.refine = v.get<bool>();
      else if (key == "median")
        o.median = v.get<bool>();
      else if (key == "min_confidence")
        o.min_confidence = v.get<double>();
      else if (key == "num_threads")
        o.num_threads = JsonGet<int>(v, field);
      else if (key == "use_simd")
        o.use_simd = v.get<bool>();
      else
        SKYSWEEP_FAIL() << "unknown depth option '" << key << "'";
    } catch (const nlohmann::json::exception& ex) {
      SKYSWEEP_FAIL() << "depth option '" << key << "': " << ex.what();
    }
  }
}

void to_json(nlohmann::json& j, const RoiSweep& s) {
  j = nlohmann::json{{"domain", s.domain},
                     {"range", {s.range.min_depth, s.range.max_depth}},
                     {"own_range", s.own_range},
                     {"num_planes", s.num_planes},
                     {"inverse_depth_step", s.inverse_depth_step},
                     {"depth_step_near", s.depth_step_near},
                     {"depth_step_far", s.depth_step_far}};
}

void from_json(const nlohmann::json& j, RoiSweep& s) {
  s.domain = j.at("domain").get<int>();
  s.range.min_depth = j.at("range").at(0).get<double>();
  s.range.max_depth = j.at("range").at(1).get<double>();
  s.own_range = j.at("own_range").get<bool>();
  s.num_planes = j.at("num_planes").get<int>();
  s.inverse_depth_step = j.at("inverse_depth_step").get<double>();
  s.depth_step_near = j.at("depth_step_near").get<double>();
  s.depth_step_far = j.at("depth_step_far").get<double>();
}

std::string ToJsonString(const DepthOptions& o) { return nlohmann::json(o).dump(2); }

DepthOptions DepthOptionsFromJsonString(const std::string& text) {
  const nlohmann::json j = ::skysweep::internal::ParseJson(text, "depth options");
  DepthOptions o;
  from_json(j, o);
  return o;
}

}  // namespace skysweep::depth
