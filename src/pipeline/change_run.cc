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
#include "skysweep/core/json_checked.h"
#include "skysweep/core/logging.h"
#include "skysweep/io/depth_io.h"
#include "skysweep/io/image_io.h"
#include "skysweep/io/roi_json.h"
#include "skysweep/io/sparse_model.h"

namespace skysweep::pipeline {

namespace fs = std::filesystem;
using nlohmann::json;

FieldError ChangeRunOptions::Validate() const {
  if (run_dir.empty()) return {"run_dir", "is required"};
  if (city_model.empty()) return {"city_model", "is required"};
  return change.Validate().Prefixed("change");
}

namespace {

// What the change analysis reads of a run folder and the options.
struct RunFolder {
  fs::path run;
  json summary;  // summary.json, read through const references (operator[] adds no keys)
  std::string sparse_dir, images_dir;
  SparseModel sparse;
  change::CityModel city;  // as read, under the options' city transform
  int planes = 0;          // num_planes of the run's first plane set
};

void ReadRunFolder(const ChangeRunOptions& o, RunFolder* f) {
  f->run = fs::path(o.run_dir);
  const std::string summary_path = (f->run / "summary.json").string();
  f->summary = internal::ParseJson(ReadFileToString(summary_path, "run summary"), summary_path);
  const json& summary = f->summary;
  SKYSWEEP_REQUIRE(summary.contains("options") && summary["options"].contains("sparse_dir") &&
                   summary.contains("key_frames") && summary["key_frames"].is_array())
      << summary_path << ": not a run summary (options.sparse_dir, key_frames)";
  f->sparse_dir = summary["options"]["sparse_dir"].get<std::string>();
  f->images_dir = summary["options"].value("images_dir", std::string());
  f->sparse = ReadSparseModel(f->sparse_dir);
  const change::CityTransform transform = o.city_transform.empty()
                                              ? change::CityTransform{}
                                              : change::ReadCityTransform(o.city_transform);
  f->city = change::ReadCityModel(o.city_model, transform);
  f->planes = summary["options"]["depth"]["plane_sets"][0].value("num_planes", 128);
}

// One key-frame's measurement from its folder; the depth maps are read again per pass.
struct Frame {
  std::string name;
  fs::path dir;
  ImageF32 depth, confidence;
  change::KeyFrameMeasurement m;
};

// The key-frame `k` of the summary: its depth (and confidence, RoIs) and camera.
Frame LoadFrame(const RunFolder& in, const json& k) {
  Frame f;
  f.name = k.at("name").get<std::string>();
  f.dir = in.run / fs::path(f.name).stem();
  const std::string depth_path = (f.dir / "depth.pfm").string();
  SKYSWEEP_REQUIRE(fs::is_regular_file(depth_path))
      << depth_path << ": missing (the run's outputs must include depth)";
  f.depth = ReadPfm(depth_path);
  if (fs::is_regular_file(f.dir / "confidence.pfm")) {
    f.confidence = ReadPfm((f.dir / "confidence.pfm").string());
    SKYSWEEP_REQUIRE(f.confidence.width() == f.depth.width() &&
                     f.confidence.height() == f.depth.height())
        << (f.dir / "confidence.pfm").string() << ": size differs from depth.pfm";
  }
  const ColmapImage* image = in.sparse.FindImage(f.name);
  SKYSWEEP_REQUIRE(image != nullptr) << in.sparse_dir << ": no camera for image '" << f.name << "'";
  change::KeyFrameMeasurement& m = f.m;
  m.image = f.name;
  m.camera = in.sparse.CameraOf(image->id).Resized(f.depth.width(), f.depth.height());
  m.depth = f.depth.view();
  if (!f.confidence.empty()) m.confidence = f.confidence.view();
  // The coarsest sweep of the key-frame, as the run saw it.
  const json& range = k.at("depth_range");
  m.inverse_depth_step =
      (1.0 / range[0].get<double>() - 1.0 / range[1].get<double>()) / std::max(1, in.planes - 1);
  for (const json& s : k.value("roi_sweeps", json::array()))
    m.inverse_depth_step = std::max(m.inverse_depth_step, s.value("inverse_depth_step", 0.0));
  if (fs::is_regular_file(f.dir / "rois.json")) {
    const RoiList list = ReadRoiJson((f.dir / "rois.json").string());
    m.rois = RoisResized(list.rois, list.width, list.height, f.depth.width(), f.depth.height());
  }
  return f;
}

// The first pass: the points of the buildings that look unchanged refine the registration.
// Writes transform_refined.json and returns the model under the refined transform; `registration`
// receives the fit's summary for changes.json.
change::CityModel RefineRegistrationPass(const RunFolder& in, const ChangeRunOptions& o,
                                         json* registration) {
  const change::CityModel& model = in.city;
  change::ChangeFusion first(model, o.change);
  std::vector<change::BuildingPoint> points;
  for (const json& k : in.summary["key_frames"]) {
    const Frame f = LoadFrame(in, k);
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
  change::CityModel refined = change::WithTransform(in.city, r.transform);
  change::WriteCityTransform((in.run / "transform_refined.json").string(), r.transform);
  *registration =
      json{{"points", r.points},
           {"median_residual_before_m", r.median_before_m},
           {"median_residual_after_m", r.median_after_m},
           {"translation_change_m",
            {r.translation_change.x(), r.translation_change.y(), r.translation_change.z()}},
           {"rotation_change_deg", r.rotation_change_deg},
           {"refined", r.refined}};
  if (r.refined) {
    SKYSWEEP_LOG(kInfo) << "change: registration refined on " << r.points << " points: median "
                        << r.median_before_m << " -> " << r.median_after_m << " m, moved "
                        << r.translation_change.norm() << " m / " << r.rotation_change_deg
                        << " deg";
  } else {
    SKYSWEEP_LOG(kInfo) << "change: registration kept: no refinement lowers the median residual ("
                        << r.median_before_m << " m on " << r.points << " points)";
  }
  return refined;
}

// The change of every key-frame against `model`, fused; writes each key-frame's change.json and,
// where its image is at hand, change.png.
change::ChangeSummary AnalyseKeyFrames(const RunFolder& in, const change::CityModel& model,
                                       const ChangeRunOptions& o) {
  change::ChangeFusion fusion(model, o.change);
  for (const json& k : in.summary["key_frames"]) {
    const Frame f = LoadFrame(in, k);
    const change::ModelView view = change::RenderModel(model, f.m.camera, o.change.num_threads);
    const change::KeyFrameChange c = change::AnalyseKeyFrame(model, view, f.m, o.change);
    fusion.Add(c);
    WriteJsonFile((f.dir / "change.json").string(), change::KeyFrameChangeToJson(model, c));
    if (!in.images_dir.empty() && fs::is_regular_file(fs::path(in.images_dir) / f.name)) {
      const ImageU8 rgb = ReadImageRgbResized((fs::path(in.images_dir) / f.name).string(),
                                              f.depth.width(), f.depth.height());
      WriteImage((f.dir / "change.png").string(),
                 change::DrawChangeOverlay(rgb.view(), view, c, f.m).view());
    }
    SKYSWEEP_LOG(kInfo) << "change: " << f.name << ": " << c.buildings.size()
                        << " model buildings, " << c.new_buildings.size() << " new";
  }
  return fusion.Result();
}

}  // namespace

change::ChangeSummary AnalyseRunFolder(const ChangeRunOptions& o) {
  ThrowIfInvalid(o.Validate());
  RunFolder in;
  ReadRunFolder(o, &in);
  json registration = nullptr;
  const change::CityModel model =
      o.refine_registration ? RefineRegistrationPass(in, o, &registration) : in.city;
  const change::ChangeSummary result = AnalyseKeyFrames(in, model, o);
  json out = change::ChangeSummaryToJson(model, result, o.change);
  if (!registration.is_null()) out["registration"] = registration;
  WriteJsonFile((in.run / "changes.json").string(), out);
  return result;
}

}  // namespace skysweep::pipeline
