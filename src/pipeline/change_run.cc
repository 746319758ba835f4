// `skysweep change --run DIR`: the change analysis of a finished run folder.
#include "skysweep/pipeline/change_run.h"

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "json_file.h"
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
  const change::CityModel model = change::ReadCityModel(o.city_model, transform);
  change::ChangeFusion fusion(model, o.change);
  for (const json& k : summary["key_frames"]) {
    const std::string name = k.at("name").get<std::string>();
    const fs::path dir = run / fs::path(name).stem();
    const std::string depth_path = (dir / "depth.pfm").string();
    SKYSWEEP_REQUIRE(fs::is_regular_file(depth_path))
        << depth_path << ": missing (run with --outputs including depth)";
    const ImageF32 depth = ReadPfm(depth_path);
    ImageF32 confidence;
    if (fs::is_regular_file(dir / "confidence.pfm")) {
      confidence = ReadPfm((dir / "confidence.pfm").string());
      SKYSWEEP_REQUIRE(confidence.width() == depth.width() && confidence.height() == depth.height())
          << (dir / "confidence.pfm").string() << ": size differs from depth.pfm";
    }
    const ColmapImage* image = sparse.FindImage(name);
    SKYSWEEP_REQUIRE(image != nullptr) << sparse_dir << ": no camera for image '" << name << "'";
    change::KeyFrameMeasurement m;
    m.image = name;
    m.camera = sparse.CameraOf(image->id).Resized(depth.width(), depth.height());
    m.depth = depth.view();
    if (!confidence.empty()) m.confidence = confidence.view();
    // The coarsest sweep of the key-frame, as the run saw it.
    const json& range = k.at("depth_range");
    const int planes = summary["options"]["depth"]["plane_sets"][0].value("num_planes", 128);
    m.inverse_depth_step =
        (1.0 / range[0].get<double>() - 1.0 / range[1].get<double>()) / std::max(1, planes - 1);
    for (const json& s : k.value("roi_sweeps", json::array()))
      m.inverse_depth_step = std::max(m.inverse_depth_step, s.value("inverse_depth_step", 0.0));
    if (fs::is_regular_file(dir / "rois.json")) {
      const RoiList list = ReadRoiJson((dir / "rois.json").string());
      const double sx = static_cast<double>(depth.width()) / list.width;
      const double sy = static_cast<double>(depth.height()) / list.height;
      for (Roi r : list.rois) {
        r.x0 *= sx;
        r.x1 *= sx;
        r.y0 *= sy;
        r.y1 *= sy;
        for (Polygon& p : r.outline)
          for (auto& v : p) {
            v[0] *= sx;
            v[1] *= sy;
          }
        m.rois.push_back(r);
      }
    }
    const change::ModelView view = change::RenderModel(model, m.camera, o.change.num_threads);
    const change::KeyFrameChange c = change::AnalyseKeyFrame(model, view, m, o.change);
    fusion.Add(c);
    WriteJsonFile((dir / "change.json").string(), change::KeyFrameChangeToJson(model, c));
    if (!images_dir.empty() && fs::is_regular_file(fs::path(images_dir) / name)) {
      const ImageU8 rgb = ReadImageRgbResized((fs::path(images_dir) / name).string(), depth.width(),
                                              depth.height());
      WriteImage((dir / "change.png").string(),
                 change::DrawChangeOverlay(rgb.view(), view, c, m).view());
    }
    SKYSWEEP_LOG(kInfo) << "change: " << name << ": " << c.buildings.size() << " model buildings, "
                        << c.new_buildings.size() << " new";
  }
  const change::ChangeSummary result = fusion.Result();
  WriteJsonFile((run / "changes.json").string(),
                change::ChangeSummaryToJson(model, result, o.change));
  return result;
}

}  // namespace skysweep::pipeline
