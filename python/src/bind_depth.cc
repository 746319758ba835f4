// Python bindings of the depth module: PlaneSet, DepthOptions (with pickling), DepthEngine and
// DepthResult, depth_range_from_points and simd_level.
#include <array>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "bindings.h"
#include "skysweep/depth/depth_engine.h"

namespace skysweep::python {
namespace {

using nlohmann::json;

std::vector<Roi> RoisFromPython(const py::object& obj) {
  std::vector<Roi> rois;
  if (obj.is_none()) return rois;
  for (const py::handle& item : obj) {
    const auto v = py::cast<std::vector<double>>(item);
    if (v.size() != 4 && v.size() != 5) {
      throw py::value_error("rois: each box must be (x0, y0, x1, y1) or (x0, y0, x1, y1, score)");
    }
    Roi r;
    r.x0 = v[0];
    r.y0 = v[1];
    r.x1 = v[2];
    r.y1 = v[3];
    if (v.size() == 5) r.score = static_cast<float>(v[4]);
    rois.push_back(r);
  }
  return rois;
}

struct PyDepthResult {
  py::array depth, confidence, plane_index;
  py::dict timings;
  double roi_area_share = 1;
  bool matched_whole_image = true;
  Camera camera;
};

// The engine with a lock: Run is not re-entrant, and Python threads may share an engine.
class PyDepthEngine {
 public:
  explicit PyDepthEngine(const depth::DepthOptions& options)
      : engine_(depth::DepthEngine::Create(options)) {}

  PyDepthResult Run(const py::sequence& images, const py::sequence& cameras,
                    const py::object& rois_obj, const py::object& ranges_obj) {
    if (py::len(images) != 5 || py::len(cameras) != 5) {
      throw py::value_error(
          "run: expected five images and five cameras (ref-2, ref-1, ref, ref+1, ref+2)");
    }
    std::vector<InputImage> inputs;
    Bundle bundle;
    static const char* kNames[5] = {"ref-2", "ref-1", "ref", "ref+1", "ref+2"};
    for (int i = 0; i < 5; ++i) {
      inputs.push_back(AsImage(images[i], std::string("images[") + std::to_string(i) + "]"));
      BundleView v{kNames[i], py::cast<Camera>(cameras[i]), inputs.back().view};
      if (i == 2) {
        bundle.reference = v;
      } else {
        bundle.matching[i < 2 ? i : i - 1] = v;
      }
    }
    const std::vector<Roi> rois = RoisFromPython(rois_obj);
    std::vector<depth::DepthRange> ranges;
    if (!ranges_obj.is_none()) {
      for (const py::handle item : py::cast<py::sequence>(ranges_obj)) {
        const auto pair = py::cast<std::pair<double, double>>(item);
        ranges.push_back({pair.first, pair.second});
      }
      if (ranges.size() != rois.size()) {
        throw py::value_error("run: roi_ranges has " + std::to_string(ranges.size()) +
                              " entries for " + std::to_string(rois.size()) + " rois");
      }
    }
    depth::DepthResult result;
    {
      py::gil_scoped_release release;
      std::lock_guard<std::mutex> lock(mutex_);
      result = engine_->Run(bundle, rois, ranges);
    }
    PyDepthResult out;
    out.depth = ToNumpy(std::move(result.depth));
    out.confidence = ToNumpy(std::move(result.confidence));
    out.plane_index = ToNumpy(std::move(result.plane_index));
    out.timings = TimingsToDict(result.timings);
    out.roi_area_share = result.roi_area_share;
    out.matched_whole_image = result.matched_whole_image;
    out.camera = result.camera;
    return out;
  }

  void SetDepthRange(double min_depth, double max_depth) {
    std::lock_guard<std::mutex> lock(mutex_);
    engine_->SetDepthRange(min_depth, max_depth);
  }
  const depth::DepthOptions& options() const { return engine_->options(); }
  std::size_t ScratchBytes() const { return engine_->ScratchBytes(); }

 private:
  std::mutex mutex_;
  std::unique_ptr<depth::DepthEngine> engine_;
};

void BindPlaneSet(py::module_& m) {
  py::class_<depth::PlaneSet>(m, "PlaneSet",
                              "Planes sharing one normal (reference frame, facing the camera), "
                              "sampled uniformly in inverse distance.")
      .def(py::init([](std::array<double, 3> normal, int num_planes) {
             depth::PlaneSet s;
             s.normal = normal;
             s.num_planes = num_planes;
             return s;
           }),
           py::arg("normal") = std::array<double, 3>{0.0, 0.0, -1.0}, py::arg("num_planes") = 128)
      .def_readwrite("normal", &depth::PlaneSet::normal, "unit normal, n_z < -0.05")
      .def_readwrite("num_planes", &depth::PlaneSet::num_planes, "[2, 512]")
      .def("__repr__", [](const depth::PlaneSet& s) {
        json j = s;
        return "PlaneSet(" + j.dump() + ")";
      });
}

// DepthOptions(**kwargs): keyword arguments naming fields, and `quality` naming a preset.
std::unique_ptr<depth::DepthOptions> DepthOptionsFromKwargs(const py::kwargs& kwargs) {
  auto opts = std::make_unique<depth::DepthOptions>();
  py::kwargs fields = kwargs;
  if (fields.contains("quality")) {  // the preset first, the other fields over it
    const std::string name = py::str(fields["quality"]);
    const std::optional<depth::DepthQuality> q = depth::DepthQualityFromString(name);
    if (!q) {
      throw py::value_error(
          "DepthOptions: quality must be 'fast', 'balanced' or 'accurate', "
          "got '" +
          name + "'");
    }
    depth::ApplyQuality(*q, opts.get());
    PyDict_DelItemString(fields.ptr(), "quality");
  }
  SetFields(py::cast(opts.get(), py::return_value_policy::reference), fields, "DepthOptions");
  return opts;
}

// The fields of DepthOptions as read-write attributes, each documented with its unit and range.
void BindDepthOptionsFields(py::class_<depth::DepthOptions>& o) {
  o.def_readwrite("scale", &depth::DepthOptions::scale, "processing scale, (0, 1]")
      .def_readwrite("min_depth", &depth::DepthOptions::min_depth, "metres, > 0")
      .def_readwrite("max_depth", &depth::DepthOptions::max_depth, "metres, > min_depth")
      .def_readwrite("plane_sets", &depth::DepthOptions::plane_sets,
                     "list of PlaneSet; total planes [2, 1024]")
      .def_readwrite("census_prefilter_sigma", &depth::DepthOptions::census_prefilter_sigma,
                     "Gaussian before Census, px, [0, 5]; 0 = off")
      .def_readwrite("p1", &depth::DepthOptions::p1, "SGM P1, bits per view, [0, p2]")
      .def_readwrite("p2", &depth::DepthOptions::p2, "SGM P2, bits per view, [p1, 1000]")
      .def_readwrite("lsd_adaptive_p2", &depth::DepthOptions::lsd_adaptive_p2,
                     "P2 -> P1 on LSD line segments")
      .def_readwrite("lsd_min_length", &depth::DepthOptions::lsd_min_length, "px, [0, 1e4]")
      .def_readwrite("lsd_line_width", &depth::DepthOptions::lsd_line_width, "px, [1, 9]")
      .def_readwrite("roi_margin", &depth::DepthOptions::roi_margin,
                     "SGM domain growth around each box, px, [0, 256]")
      .def_readwrite("refine", &depth::DepthOptions::refine, "parabola sub-plane refinement")
      .def_readwrite("median", &depth::DepthOptions::median, "3x3 median of the depth map")
      .def_readwrite("min_confidence", &depth::DepthOptions::min_confidence,
                     "confidence below this -> invalid, [0, 1]")
      .def_readwrite("num_threads", &depth::DepthOptions::num_threads,
                     "0 = default (set_num_threads), [0, 256]")
      .def_readwrite("use_simd", &depth::DepthOptions::use_simd, "AVX2 / AVX-512 kernels")
      .def_readwrite("per_roi_planes", &depth::DepthOptions::per_roi_planes,
                     "each RoI domain sweeps its own depth range (given as roi_ranges)")
      .def_readwrite("roi_fine_step", &depth::DepthOptions::roi_fine_step,
                     "per_roi_planes: all planes over the own range (a finer step) instead of "
                     "the image's planes inside it")
      .def_readwrite("bilinear_sampling", &depth::DepthOptions::bilinear_sampling,
                     "bilinear interpolation of the matching costs between pixels")
      .def_readwrite("matching_upsampling", &depth::DepthOptions::matching_upsampling,
                     "1 or 2: matching images upsampled before Census (half-pixel samples)")
      .def_readwrite("coarse_to_fine", &depth::DepthOptions::coarse_to_fine,
                     "half-resolution sweep of all planes, then a band of planes per pixel (the "
                     "default); False = the exact sweep, every plane at full resolution")
      .def_readwrite("band_planes", &depth::DepthOptions::band_planes,
                     "coarse_to_fine: narrowest band, a multiple of 16")
      .def_readwrite("max_band_planes", &depth::DepthOptions::max_band_planes,
                     "coarse_to_fine: widest band (depth edges), a multiple of 16")
      .def_readwrite("ambiguous_band_planes", &depth::DepthOptions::ambiguous_band_planes,
                     "coarse_to_fine: band where the coarse cost is ambiguous, a multiple of 16 "
                     "(used clamped into [band_planes, max_band_planes])")
      .def_readwrite("coarse_min_size", &depth::DepthOptions::coarse_min_size,
                     "coarse_to_fine: images whose coarse image is smaller (px, a side) run the "
                     "exact sweep; with RoIs each coarse pass covers at least half of it a side, "
                     "[0, 4096]");
}

void BindDepthOptions(py::module_& m) {
  py::class_<depth::DepthOptions> o(m, "DepthOptions", R"doc(
Options of the selective multi-view plane-sweep depth engine. Construct with keyword arguments,
e.g. DepthOptions(scale=0.5, min_depth=20, max_depth=200); quality='fast' | 'balanced' |
'accurate' starts from that preset (the other arguments apply over it). Fields (units and ranges as in the
C++ header include/skysweep/depth/depth_options.h); plane_sets is copied on access: assign a new
list to change it.)doc");
  o.def(py::init([](const py::kwargs& kwargs) { return DepthOptionsFromKwargs(kwargs); }));
  BindDepthOptionsFields(o);
  o.def("total_planes", &depth::DepthOptions::TotalPlanes)
      .def(
          "validate", [](const depth::DepthOptions& d) { return d.Validate().message(); },
          "Empty string when valid, else one line naming the field and its range.")
      .def(
          "to_json", [](const depth::DepthOptions& d) { return depth::ToJsonString(d); },
          "The options as a JSON text (every field).")
      .def_static("from_json", &depth::DepthOptionsFromJsonString, py::arg("text"),
                  "Options from a JSON text; missing keys keep their defaults, unknown keys "
                  "raise ValueError.")
      .def("__eq__",
           [](const depth::DepthOptions& a, const depth::DepthOptions& b) {
             return depth::ToJsonString(a) == depth::ToJsonString(b);
           })
      .def("__repr__",
           [](const depth::DepthOptions& d) {
             return "DepthOptions(" + depth::ToJsonString(d) + ")";
           })
      .def(py::pickle([](const depth::DepthOptions& d) { return depth::ToJsonString(d); },
                      [](const std::string& s) { return depth::DepthOptionsFromJsonString(s); }));
}

void BindDepthResult(py::module_& m) {
  py::class_<PyDepthResult>(m, "DepthResult",
                            "Depth of the reference view at processing scale (options.scale).")
      .def_readonly("depth", &PyDepthResult::depth, "float32 HxW z-depth in metres, 0 = invalid")
      .def_readonly("confidence", &PyDepthResult::confidence, "float32 HxW in [0, 1]")
      .def_readonly("plane_index", &PyDepthResult::plane_index,
                    "float32 HxW winning plane (fractional), -1 outside the RoIs")
      .def_readonly("timings", &PyDepthResult::timings, "dict stage -> milliseconds")
      .def_readonly("roi_area_share", &PyDepthResult::roi_area_share)
      .def_readonly("matched_whole_image", &PyDepthResult::matched_whole_image,
                    "the whole image was matched (no RoIs, or their SGM domains would have "
                    "matched more cost-volume cells); depth is kept inside the boxes")
      .def_readonly("camera", &PyDepthResult::camera, "reference camera at processing scale");
}

void BindDepthEngine(py::module_& m) {
  py::class_<PyDepthEngine>(m, "DepthEngine", R"doc(
Reusable plane-sweep depth engine (its scratch buffers are sized once and reused).

    engine = DepthEngine(DepthOptions(min_depth=40, max_depth=160))
    result = engine.run(images, cameras, rois=[(x0, y0, x1, y1), ...])

images: five uint8 arrays (HxW gray or HxWx3 RGB) in acquisition order ref-2, ref-1, ref, ref+1,
ref+2, each of the size of its camera; used in place when rows are contiguous, copied otherwise.
cameras: five Camera. rois: boxes in reference-image pixels; None = the full image.)doc")
      .def(py::init<const depth::DepthOptions&>(), py::arg("options"),
           "ValueError with options.validate()'s message when the options are invalid.")
      .def("run", &PyDepthEngine::Run, py::arg("images"), py::arg("cameras"),
           py::arg("rois") = py::none(), py::arg("roi_ranges") = py::none(),
           "Returns a DepthResult (the GIL is released meanwhile). roi_ranges: one (min_depth, "
           "max_depth) per RoI for per_roi_planes, (0, 0) = the engine's range.")
      .def("set_depth_range", &PyDepthEngine::SetDepthRange, py::arg("min_depth"),
           py::arg("max_depth"))
      .def_property_readonly("options", &PyDepthEngine::options)
      .def_property_readonly("scratch_bytes", &PyDepthEngine::ScratchBytes);
}

// depth_range_from_points and simd_level.
void BindDepthFunctions(py::module_& m) {
  m.def(
      "depth_range_from_points",
      [](const Camera& camera, const py::array_t<double>& points, double low, double high,
         double margin) {
        if (points.ndim() != 2 || points.shape(1) != 3) {
          throw py::value_error("points: expected shape (N, 3)");
        }
        std::vector<Eigen::Vector3d> pts;
        auto p = points.unchecked<2>();
        for (py::ssize_t i = 0; i < points.shape(0); ++i)
          pts.emplace_back(p(i, 0), p(i, 1), p(i, 2));
        const depth::DepthRange r = depth::DepthRangeFromPoints(camera, pts, low, high, margin);
        return py::make_tuple(r.min_depth, r.max_depth);
      },
      py::arg("camera"), py::arg("points"), py::arg("low_percentile") = 2.0,
      py::arg("high_percentile") = 98.0, py::arg("margin") = 0.1,
      "(min_depth, max_depth) of the points in front of the camera that project into it.");
  m.def("simd_level", &depth::ActiveSimdLevel, "'avx512', 'avx2' or 'scalar'.");
}

}  // namespace

void BindDepth(py::module_& m) {
  BindPlaneSet(m);
  BindDepthOptions(m);
  BindDepthResult(m);
  BindDepthEngine(m);
  BindDepthFunctions(m);
}

}  // namespace skysweep::python
