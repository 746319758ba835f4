// Building RoIs of one image from files (detect_job.h).
#include "skysweep/pipeline/detect_job.h"

#include <filesystem>
#include <functional>
#include <memory>
#include <vector>

#include "skysweep/core/error.h"
#include "skysweep/io/image_io.h"
#include "skysweep/io/roi_mask.h"
#include "torch_module.h"

namespace skysweep::pipeline {
namespace {

namespace fs = std::filesystem;

// out_path with its extension replaced by "_mask.png" (rois.json -> rois_mask.png).
std::string DefaultMaskPath(const std::string& out_path) {
  const fs::path p(out_path);
  return (p.parent_path() / (p.stem().string() + "_mask.png")).string();
}

// The boxes of boxes_path, which must be for an image of width x height.
std::vector<Roi> ReadGivenBoxes(const DetectRequest& r, int width, int height) {
  const RoiList given = ReadRoiJson(r.boxes_path);
  SKYSWEEP_REQUIRE(given.width == width && given.height == height)
      << r.boxes_path << ": boxes are for a " << given.width << "x" << given.height << " image, "
      << r.image_path << " is " << width << "x" << height;
  return given.rois;
}

// One output: its path and a writer that writes it there atomically.
struct OutputFile {
  std::string path;
  std::function<void(const std::string& path)> write;
};

// Writes the files in order; when one fails, removes those written before it and rethrows.
void WriteAllOrNone(const std::vector<OutputFile>& files) {
  for (std::size_t i = 0; i < files.size(); ++i) {
    try {
      files[i].write(files[i].path);
    } catch (...) {
      std::error_code ignore;
      for (std::size_t k = 0; k < i; ++k) fs::remove(files[k].path, ignore);
      throw;
    }
  }
}

}  // namespace

FieldError DetectRequest::Validate() const {
  if (model_path.empty()) return {"model_path", "is required"};
  if (image_path.empty()) return {"image_path", "is required"};
  if (out_path.empty()) return {"out_path", "is required"};
  if (!boxes_path.empty() && !detect.masks) {
    return {"boxes_path", "asks for the outlines of the given boxes: masks must be on"};
  }
  return detect.Validate().Prefixed("detect");
}

DetectRunResult RunDetect(const DetectRequest& r) {
  ThrowIfInvalid(r.Validate());

  // ---- inputs: the detector first (without the LibTorch module nothing else matters).
  const std::unique_ptr<ModuleDetector> detector = LoadModuleDetector(r.model_path);
  const ImageU8 image = ReadImageRgb(r.image_path);
  DetectRunResult out;
  out.rois.image = fs::path(r.image_path).filename().string();
  out.rois.width = image.width();
  out.rois.height = image.height();
  const std::vector<Roi> given =
      r.boxes_path.empty() ? std::vector<Roi>{} : ReadGivenBoxes(r, image.width(), image.height());

  // ---- compute.
  out.rois.rois = r.boxes_path.empty() ? detector->Detect(image.view(), r.detect)
                                       : detector->Outlines(image.view(), given, r.detect);
  out.num_buildings = static_cast<int>(out.rois.rois.size());
  const bool masks = detector->has_masks() && r.detect.masks;
  const ImageU16 labels =
      masks ? RasterizeOutlines(out.rois.rois, out.rois.width, out.rois.height) : ImageU16{};
  const ImageU8 overlay =
      r.overlay_path.empty() ? ImageU8{} : DrawRoiOverlay(image.view(), out.rois.rois);

  // ---- outputs.
  out.out_path = r.out_path;
  std::vector<OutputFile> files = {
      {out.out_path, [&](const std::string& path) { WriteRoiJson(path, out.rois); }}};
  if (masks) {
    out.mask_path = r.mask_path.empty() ? DefaultMaskPath(r.out_path) : r.mask_path;
    files.push_back({out.mask_path, [&](const std::string& path) {
                       WriteFileAtomically(path, [&](const std::string& temp) {
                         WriteImage16(temp, labels.view());
                       });
                     }});
  }
  if (!r.overlay_path.empty()) {
    out.overlay_path = r.overlay_path;
    files.push_back({out.overlay_path, [&](const std::string& path) {
                       WriteFileAtomically(path, [&](const std::string& temp) {
                         WriteImage(temp, overlay.view());
                       });
                     }});
  }
  WriteAllOrNone(files);
  return out;
}

}  // namespace skysweep::pipeline
