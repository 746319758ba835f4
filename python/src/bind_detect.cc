// Python bindings of the building detector: Detector and run_detect (`skysweep detect`), in a
// build with LibTorch only; the attribute HAVE_TORCH says whether they are there.
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "bindings.h"
#include "skysweep/pipeline/detect_job.h"
#ifdef SKYSWEEP_HAVE_TORCH
#include "skysweep/pipeline/detector_module.h"
#endif

namespace skysweep::python {

#ifdef SKYSWEEP_HAVE_TORCH
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

py::list RoisToPython(const std::vector<Roi>& rois) {
  py::list out;
  for (const Roi& r : rois) out.append(py::make_tuple(r.x0, r.y0, r.x1, r.y1, r.score));
  return out;
}

// (x0, y0, x1, y1, score, outline) per RoI, the outline a list of polygons of (x, y).
py::list RoisWithOutlinesToPython(const std::vector<Roi>& rois) {
  py::list out;
  for (const Roi& r : rois) {
    py::list outline;
    for (const Polygon& p : r.outline) {
      py::list vertices;
      for (const auto& v : p) vertices.append(py::make_tuple(v[0], v[1]));
      outline.append(vertices);
    }
    out.append(py::make_tuple(r.x0, r.y0, r.x1, r.y1, r.score, outline));
  }
  return out;
}

// pipeline::RunDetect from keyword arguments (the flags of `skysweep detect`).
// Optional paths are None when not given (an empty path would come back from Python as ".").
using OptionalPath = std::optional<fs::path>;
py::dict RunDetect(const fs::path& model_path, const fs::path& image_path, const fs::path& out_path,
                   const OptionalPath& overlay_path, const OptionalPath& mask_path,
                   const OptionalPath& boxes_path, float score_threshold, double scale,
                   int tile_width, int tile_height, const std::string& nms, double nms_iou,
                   int max_proposals, int num_threads, bool masks) {
  const auto text = [](const OptionalPath& p) { return p ? p->string() : std::string(); };
  pipeline::DetectRequest r;
  r.model_path = model_path.string();
  r.image_path = image_path.string();
  r.out_path = out_path.string();
  r.overlay_path = text(overlay_path);
  r.mask_path = text(mask_path);
  r.boxes_path = text(boxes_path);
  r.detect.score_threshold = score_threshold;
  r.detect.scale = scale;
  r.detect.tile_width = tile_width;
  r.detect.tile_height = tile_height;
  r.detect.nms.method = detect::NmsMethodFromString(nms);
  r.detect.nms.iou_threshold = nms_iou;
  r.detect.max_proposals = max_proposals;
  r.detect.num_threads = num_threads;
  r.detect.masks = masks;
  ThrowIfInvalid(r.Validate());  // ValueError with .field
  RequirePath(r.model_path, "detector model file");
  RequirePath(r.image_path, "image file");
  pipeline::DetectRunResult out;
  {
    py::gil_scoped_release release;
    out = FileCall([&] { return pipeline::RunDetect(r); });
  }
  const auto path_or_none = [](const std::string& p) -> py::object {
    return p.empty() ? py::object(py::none()) : py::object(py::str(p));
  };
  py::dict d;
  d["num_buildings"] = out.num_buildings;
  d["rois"] = RoisWithOutlinesToPython(out.rois.rois);
  d["width"] = out.rois.width;
  d["height"] = out.rois.height;
  d["out_path"] = out.out_path;
  d["mask_path"] = path_or_none(out.mask_path);
  d["overlay_path"] = path_or_none(out.overlay_path);
  return d;
}

}  // namespace
#endif

void BindDetect(py::module_& m) {
#ifdef SKYSWEEP_HAVE_TORCH
  struct PyDetector {
    std::unique_ptr<pipeline::ModuleDetector> detector;
    detect::DetectOptions options;
    std::string path;
  };
  // Detections of a numpy image, computed without the GIL.
  static const auto DetectWithoutGil = [](const PyDetector& d, const py::object& image) {
    const InputImage in = AsImage(image, "image");
    py::gil_scoped_release release;
    return d.detector->Detect(in.view, d.options);
  };
  py::class_<PyDetector>(m, "Detector", R"doc(
Faster R-CNN building detector (LibTorch, loaded with the first Detector). Detector(model_path, score_threshold=0.5, scale=0,
num_threads=2); detect(image) -> list of (x0, y0, x1, y1, score) in the image's pixels, highest
score first; detect_outlines(image) adds each box's building outline (models with a mask head).
scale 0 = the model's own input size.)doc")
      .def(py::init(
               [](const std::string& path, float score_threshold, double scale, int num_threads) {
                 RequirePath(path, "detector model file");
                 auto d = std::make_unique<PyDetector>();
                 d->options.score_threshold = score_threshold;
                 d->options.scale = scale;
                 d->options.num_threads = num_threads;
                 ThrowIfInvalid(d->options.Validate());
                 d->path = path;
                 py::gil_scoped_release release;
                 d->detector = FileCall([&] { return pipeline::LoadModuleDetector(path); });
                 return d;
               }),
           py::arg("model_path"), py::arg("score_threshold") = 0.5f, py::arg("scale") = 0.0,
           py::arg("num_threads") = 2)
      .def(
          "detect",
          [](const PyDetector& d, const py::object& image) {
            return RoisToPython(DetectWithoutGil(d, image));
          },
          py::arg("image"), "Boxes (x0, y0, x1, y1, score) of an RGB or gray uint8 image.")
      .def(
          "detect_outlines",
          [](const PyDetector& d, const py::object& image) {
            return RoisWithOutlinesToPython(DetectWithoutGil(d, image));
          },
          py::arg("image"),
          "Boxes with building outlines: (x0, y0, x1, y1, score, outline), outline a list of "
          "polygons, each a list of (x, y) in image pixels (empty without a mask head).")
      .def_property_readonly(
          "has_masks", [](const PyDetector& d) { return d.detector->config().mask_head; },
          "whether the model has a mask head (detect_outlines gives outlines)")
      .def_property_readonly("config",
                             [](const PyDetector& d) {
                               return JsonToPython(json::parse(d.detector->config().ToJson()));
                             })
      .def_property_readonly("model_path", [](const PyDetector& d) { return d.path; });
  const detect::DetectOptions defaults;  // the keyword defaults are those of DetectOptions
  m.def("run_detect", &RunDetect, py::arg("model_path"), py::arg("image_path"), py::arg("out_path"),
        py::kw_only(), py::arg("overlay_path") = py::none(), py::arg("mask_path") = py::none(),
        py::arg("boxes_path") = py::none(), py::arg("score_threshold") = defaults.score_threshold,
        py::arg("scale") = defaults.scale, py::arg("tile_width") = defaults.tile_width,
        py::arg("tile_height") = defaults.tile_height,
        py::arg("nms") = std::string(detect::ToString(defaults.nms.method)),
        py::arg("nms_iou") = defaults.nms.iou_threshold,
        py::arg("max_proposals") = defaults.max_proposals,
        py::arg("num_threads") = defaults.num_threads, py::arg("masks") = defaults.masks,
        R"doc(
`skysweep detect`: detects the buildings of the image (or, with boxes_path, outlines the boxes of
that RoI JSON) and writes out_path (RoI JSON), the mask image of a model with a mask head
(mask_path; default: out_path with .json replaced by _mask.png) and, with overlay_path, the image
with the boxes drawn, the same bytes as the CLI. Returns a dict: num_buildings, rois (as
Detector.detect_outlines), width, height, and out_path, mask_path, overlay_path (None when not
written).)doc");
  m.attr("HAVE_TORCH") = true;
#else
  m.attr("HAVE_TORCH") = false;
#endif
}

}  // namespace skysweep::python
