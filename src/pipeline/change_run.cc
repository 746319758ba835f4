// `skysweep change --run DIR`: the change analysis of a finished run folder.
#include "skysweep/pipeline/change_run.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "json_file.h"
#include "roi_source.h"
#include "skysweep/change/registration.h"
#include "skysweep/core/error.h"
#include "skysweep/core/logging.h"
#include "skysweep/io/depth_io.h"
#include "skysweep/io/image_io.h"
#include "skysweep/io/roi_json.h"
#include "skysweep/io/sparse_model.h"

namespace skysweep::pipeline {

namespace fs = std::filesystem;
using nlohmann::json;

std::string ChangeRunOptions::Validate() const {
  if (run_dir.empty()) return "run_dir is required";
  if (city_model.empty()) return "city_model is required";
  if (std::string e = change.Validate(); !e.empty()) return "change." + e;
  return "";
}

namespace {

json ReadJsonFile(const std::string& path) {
  const std::string text = ReadFileToString(path, "run summary");
  try {
    return json::parse(text);
  } catch (const json::parse_error& e) {
    SKYSWEEP_FAIL() << path << ": not JSON (" << e.what() << ")";
  }
}

}  // namespace

change::ChangeSummary AnalyseRunFolder(const ChangeRunOptions& o) {
  const std::string error = o.Validate();
  SKYSWEEP_REQUIRE(error.empty()) << error;
  const fs::path run(o.run_dir);
  const std::string summary_path = (run / "summary.json").string();
  const json summary = ReadJsonFile(summary_path);
  SKYSWEEP_REQUIRE(summary.contains("options") && summary["options"].contains("sparse_dir") &&
                   summary.contains("key_frames") && summary["key_frames"].is_array())
      << summary_path << ": not a run summary (options.sparse_dir, key_frames)";
  const std::string sparse_dir = summary["options"]["sparse_dir"].get<std::string>();
  const std::string images_dir = summary["options"].value("images_dir", std::string());
  const SparseModel sparse = ReadSparseModel(sparse_dir);
  const change::CityTransform transform = o.city_transform.empty()
                                              ? change::CityTransform{}
                                              : change::ReadCityTransform(o.city_transform);
  const change::CityModel read = change::ReadCityModel(o.city_model, transform);
  const int planes = summary["options"]["depth"]["plane_sets"][0].value("num_planes", 128);

  // One key-frame's measurement from its folder; the depth maps are read again per pass.
  struct Frame {
    std::string name;
    fs::path dir;
    ImageF32 depth, confidence;
    change::KeyFrameMeasurement m;
  };
  auto load = [&](const json& k) {
    Frame f;
    f.name = k.at("name").get<std::string>();
    f.dir = run / fs::path(f.name).stem();
    const std::string depth_path = (f.dir / "depth.pfm").string();
    SKYSWEEP_REQUIRE(fs::is_regular_file(depth_path))
        << depth_path << ": missing (run with --outputs including depth)";
    f.depth = ReadPfm(depth_path);
    if (fs::is_regular_file(f.dir / "confidence.pfm")) {
      f.confidence = ReadPfm((f.dir / "confidence.pfm").string());
      SKYSWEEP_REQUIRE(f.confidence.width() == f.depth.width() &&
                       f.confidence.height() == f.depth.height())
          << (f.dir / "confidence.pfm").string() << ": size differs from depth.pfm";
    }
    const ColmapImage* image = sparse.FindImage(f.name);
    SKYSWEEP_REQUIRE(image != nullptr) << sparse_dir << ": no camera for image '" << f.name << "'";
    change::KeyFrameMeasurement& m = f.m;
    m.image = f.name;
    m.camera = sparse.CameraOf(image->id).Resized(f.depth.width(), f.depth.height());
    m.depth = f.depth.view();
    if (!f.confidence.empty()) m.confidence = f.confidence.view();
    // The coarsest sweep of the key-frame, as the run saw it.
    const json& range = k.at("depth_range");
    m.inverse_depth_step =
        (1.0 / range[0].get<double>() - 1.0 / range[1].get<double>()) / std::max(1, planes - 1);
    for (const json& s : k.value("roi_sweeps", json::array()))
      m.inverse_depth_step = std::max(m.inverse_depth_step, s.value("inverse_depth_step", 0.0));
    if (fs::is_regular_file(f.dir / "rois.json")) {
      const RoiList list = ReadRoiJson((f.dir / "rois.json").string());
      m.rois = RoisResized(list.rois, list.width, list.height, f.depth.width(), f.depth.height());
    }
    return f;
  };

  // Optional first pass: the points of the buildings that look unchanged refine the registration.
  change::CityModel model = read;
  json registration = nullptr;
  if (o.refine_registration) {
    change::ChangeFusion first(model, o.change);
    std::vector<change::BuildingPoint> points;
    for (const json& k : summary["key_frames"]) {
      const Frame f = load(k);
      const change::ModelView view = change::RenderModel(model, f.m.camera, o.change.num_threads);
      first.Add(change::AnalyseKeyFrame(model, view, f.m, o.change));
      const auto p = change::BuildingPointsOfKeyFrame(model, view, f.m);
      points.insert(points.end(), p.begin(), p.end());
    }
    const std::vector<bool> keep = change::LooksUnchanged(first.Result());
    points.erase(std::remove_if(points.begin(), points.end(),
                                [&](const change::BuildingPoint& p) { return !keep[p.building]; }),
                 points.end());
    const change::RegistrationResult r = change::RefineRegistration(model, points);
    model = change::WithTransform(read, r.transform);
    change::WriteCityTransform((run / "transform_refined.json").string(), r.transform);
    registration =
        json{{"points", r.points},
             {"median_residual_before_m", r.median_before_m},
             {"median_residual_after_m", r.median_after_m},
             {"translation_change_m",
              {r.translation_change.x(), r.translation_change.y(), r.translation_change.z()}},
             {"rotation_change_deg", r.rotation_change_deg}};
    SKYSWEEP_LOG(kInfo) << "change: registration refined on " << r.points << " points: median "
                        << r.median_before_m << " -> " << r.median_after_m << " m, moved "
                        << r.translation_change.norm() << " m / " << r.rotation_change_deg
                        << " deg";
  }

  change::ChangeFusion fusion(model, o.change);
  for (const json& k : summary["key_frames"]) {
    const Frame f = load(k);
    const change::ModelView view = change::RenderModel(model, f.m.camera, o.change.num_threads);
    const change::KeyFrameChange c = change::AnalyseKeyFrame(model, view, f.m, o.change);
    fusion.Add(c);
    WriteJsonFile((f.dir / "change.json").string(), change::KeyFrameChangeToJson(model, c));
    if (!images_dir.empty() && fs::is_regular_file(fs::path(images_dir) / f.name)) {
      const ImageU8 rgb = ReadImageRgbResized((fs::path(images_dir) / f.name).string(),
                                              f.depth.width(), f.depth.height());
      WriteImage((f.dir / "change.png").string(),
                 change::DrawChangeOverlay(rgb.view(), view, c, f.m).view());
    }
    SKYSWEEP_LOG(kInfo) << "change: " << f.name << ": " << c.buildings.size()
                        << " model buildings, " << c.new_buildings.size() << " new";
  }
  const change::ChangeSummary result = fusion.Result();
  json out = change::ChangeSummaryToJson(model, result, o.change);
  if (!registration.is_null()) out["registration"] = registration;
  WriteJsonFile((run / "changes.json").string(), out);
  return result;
}

}  // namespace skysweep::pipeline
