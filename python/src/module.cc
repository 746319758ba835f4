// The `skysweep` Python extension (skysweep._skysweep): bindings mirroring the library modules
// core, io, depth, detect, synth and pipeline. numpy in and out; images cross as views where the
// layout allows (uint8, rows of interleaved channels), otherwise as one contiguous copy.
// Errors: InputError -> ValueError, file problems -> OSError, other skysweep errors ->
// RuntimeError, all with the library's one-line message. The GIL is released while computing.
#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <filesystem>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <thread>

#include "skysweep/core/allocator.h"
#include "skysweep/core/error.h"
#include "skysweep/core/logging.h"
#include "skysweep/core/parallel.h"
#include "skysweep/depth/depth_engine.h"
#include "skysweep/io/sparse_model.h"
#include "skysweep/pipeline/detect_job.h"
#include "skysweep/pipeline/key_frame_job.h"
#include "skysweep/pipeline/pipeline.h"
#include "skysweep/synth/synth.h"
#ifdef SKYSWEEP_HAVE_TORCH
#include "pipeline/torch_module.h"
#endif

namespace py = pybind11;

namespace skysweep::python {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

// A file could not be read or written (raised as OSError).
class FileError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// Runs `fn`, turning the library's input errors into OSError: for entry points whose input is
// files (a model folder, a detector file, a sequence).
template <typename Fn>
auto FileCall(Fn&& fn) -> decltype(fn()) {
  try {
    return fn();
  } catch (const InputError& e) {
    throw FileError(e.what());
  }
}

void RequirePath(const std::string& path, const char* what) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    throw FileError(path + ": no such " + what);
  }
}

// ---------------------------------------------------------------------------------------------
// numpy <-> images

// An input image as a view; `keep` holds the array (the original or a contiguous copy) alive.
struct InputImage {
  py::array keep;
  ImageView<const std::uint8_t> view;
};

InputImage AsImage(const py::handle& obj, const std::string& what) {
  py::array arr = py::array::ensure(obj);
  if (!arr) throw py::value_error(what + ": expected a numpy array");
  if (arr.dtype().kind() != 'u' || arr.itemsize() != 1) {
    throw py::value_error(what + ": expected dtype uint8, got " +
                          py::str(arr.dtype()).cast<std::string>());
  }
  const int ndim = static_cast<int>(arr.ndim());
  if (ndim != 2 && !(ndim == 3 && (arr.shape(2) == 1 || arr.shape(2) == 3))) {
    throw py::value_error(
        what + ": expected shape HxW or HxWx3, got " +
        py::str(py::tuple(py::cast(std::vector<py::ssize_t>(arr.shape(), arr.shape() + ndim))))
            .cast<std::string>());
  }
  const int channels = ndim == 3 ? static_cast<int>(arr.shape(2)) : 1;
  auto is_view_layout = [&](const py::array& a) {
    const bool channels_packed = ndim == 2 || a.strides(2) == 1;
    return channels_packed && a.strides(1) == channels && a.strides(0) > 0 &&
           a.strides(0) >= a.shape(1) * channels;
  };
  if (!is_view_layout(arr)) {
    arr = py::module_::import("numpy").attr("ascontiguousarray")(arr);
  }
  InputImage image;
  image.keep = arr;
  image.view = ImageView<const std::uint8_t>(
      static_cast<const std::uint8_t*>(arr.data()), static_cast<int>(arr.shape(1)),
      static_cast<int>(arr.shape(0)), channels, arr.strides(0));
  return image;
}

// Moves an image into a numpy array that owns it (no copy).
template <typename T>
py::array ToNumpy(Image<T>&& image) {
  auto* owner = new Image<T>(std::move(image));
  py::capsule capsule(owner, [](void* p) { delete static_cast<Image<T>*>(p); });
  const auto item = static_cast<py::ssize_t>(sizeof(T));
  std::vector<py::ssize_t> shape = {owner->height(), owner->width()};
  std::vector<py::ssize_t> strides = {owner->stride() * item, owner->channels() * item};
  if (owner->channels() > 1) {
    shape.push_back(owner->channels());
    strides.push_back(item);
  }
  return py::array_t<T>(shape, strides, owner->data(), capsule);
}

py::dict TimingsToDict(const StageTimings& t) {
  py::dict d;
  for (const auto& [stage, ms] : t.stages) d[py::str(stage)] = ms;
  return d;
}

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

// Sets the attributes of `self` from keyword arguments (ValueError for unknown names).
void SetFields(py::object self, const py::kwargs& kwargs, const char* type_name) {
  for (const auto& [key, value] : kwargs) {
    const std::string name = py::str(key);
    if (!py::hasattr(self, key)) {
      throw py::value_error(std::string(type_name) + ": unknown field '" + name + "'");
    }
    self.attr(key) = value;
  }
}

json JsonFromPython(const py::object& obj) {
  const std::string text = py::module_::import("json").attr("dumps")(obj).cast<std::string>();
  return json::parse(text);
}

py::object JsonToPython(const json& j) {
  return py::module_::import("json").attr("loads")(j.dump());
}

// ---------------------------------------------------------------------------------------------
// depth

struct PyDepthResult {
  py::array depth, confidence, plane_index;
  py::dict timings;
  double roi_area_share = 1;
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

// ---------------------------------------------------------------------------------------------
// pipeline

std::string FollowToString(pipeline::FollowMode m) { return pipeline::ToString(m); }

pipeline::FollowMode FollowFromString(const std::string& s) {
  const std::optional<pipeline::FollowMode> mode = pipeline::FollowModeFromString(s);
  if (!mode) throw py::value_error("follow must be 'off', 'dir' or 'stdin', got '" + s + "'");
  return *mode;
}

py::dict KeyFrameToDict(const pipeline::KeyFrameSummary& k) {
  py::dict d;
  d["name"] = k.name;
  d["index"] = k.index;
  d["num_rois"] = k.num_rois;
  d["roi_area_share"] = k.roi_area_share;
  d["depth_range"] = py::make_tuple(k.min_depth, k.max_depth);
  d["timings_ms"] = TimingsToDict(k.timings);
  d["latency_ms"] = k.latency_ms;
  d["full_depth_ms"] = k.full_depth_ms;
  d["selective_speedup"] = k.speedup;
  d["agreement_within_one_plane"] = k.agreement;
  return d;
}

py::dict RunSummaryToDict(const pipeline::RunSummary& s) {
  py::list frames, skipped;
  for (const auto& k : s.key_frames) frames.append(KeyFrameToDict(k));
  for (const auto& f : s.skipped_frames) {
    py::dict d;
    d["name"] = f.name;
    d["reason"] = f.reason;
    skipped.append(d);
  }
  py::dict d;
  d["key_frames"] = frames;
  d["frames_seen"] = s.frames_seen;
  d["skipped_frames"] = skipped;
  d["interrupted"] = s.interrupted;
  d["resumed_key_frames"] = s.resumed_key_frames;
  d["total_s"] = s.total_s;
  return d;
}

pipeline::KeyFrameOutputs OutputsFromString(const std::string& list) {
  pipeline::KeyFrameOutputs outputs;
  const std::string error = pipeline::KeyFrameOutputs::FromString(list, &outputs);
  if (!error.empty()) throw py::value_error("outputs: " + error);
  return outputs;
}

void CheckRunOptions(const pipeline::RunOptions& o) {
  const std::string error = o.Validate();
  if (!error.empty()) throw py::value_error(error);
  RequirePath(o.sparse_dir, "sparse model folder");
  RequirePath(o.images_dir, "images folder");
}

// RunPipeline on a thread of its own, so that Ctrl-C (KeyboardInterrupt) stops it cleanly after
// the current stage, as in the CLI: finished key-frames, summary.json and report.html stay.
py::dict RunSequence(const pipeline::RunOptions& options) {
  CheckRunOptions(options);
  std::atomic<bool> stop{false};
  std::mutex mutex;
  std::condition_variable cv;
  bool done = false;
  pipeline::RunSummary summary;
  std::exception_ptr error;
  std::thread worker([&] {
    try {
      summary = pipeline::RunPipeline(options, &stop);
    } catch (...) {
      error = std::current_exception();
    }
    std::lock_guard<std::mutex> lock(mutex);
    done = true;
    cv.notify_all();
  });
  bool interrupted = false;
  while (true) {
    {
      py::gil_scoped_release release;
      std::unique_lock<std::mutex> lock(mutex);
      if (cv.wait_for(lock, std::chrono::milliseconds(100), [&] { return done; })) break;
    }
    if (!interrupted && PyErr_CheckSignals() != 0) {
      interrupted = true;  // the exception stays set until the run has stopped
      stop = true;
    }
  }
  worker.join();
  if (interrupted) throw py::error_already_set();
  if (error) FileCall([&] { std::rethrow_exception(error); });
  return RunSummaryToDict(summary);
}

// ---------------------------------------------------------------------------------------------
// synth

synth::FlightOptions FlightOptionsFrom(const py::kwargs& kwargs) {
  json j = synth::FlightOptions{};
  j.merge_patch(JsonFromPython(kwargs));
  synth::FlightOptions o;
  try {
    o = j.get<synth::FlightOptions>();
  } catch (const json::exception& e) {
    throw py::value_error(std::string("flight options: ") + e.what());
  }
  const std::string error = o.Validate();
  if (!error.empty()) throw py::value_error(error);
  return o;
}

py::dict FrameToDict(synth::RenderedFrame&& f) {
  py::dict d;
  d["name"] = f.name;
  d["camera"] = f.camera;
  d["image"] = ToNumpy(std::move(f.image));
  d["depth"] = ToNumpy(std::move(f.depth));
  d["instance_mask"] = ToNumpy(std::move(f.instance_mask));
  py::list boxes;
  for (const auto& b : f.boxes) {
    py::dict bd;
    bd["instance"] = b.instance;
    bd["box"] = py::make_tuple(b.x0, b.y0, b.x1, b.y1);
    bd["visible_pixels"] = b.visible_pixels;
    bd["visible_fraction"] = b.visible_fraction;
    bd["truncated"] = b.truncated;
    bd["ignore"] = b.ignore;
    boxes.append(bd);
  }
  d["boxes"] = boxes;
  return d;
}

// ---------------------------------------------------------------------------------------------

py::array PointsToNumpy(const std::vector<Eigen::Vector3d>& points) {
  py::array_t<double> out({static_cast<py::ssize_t>(points.size()), py::ssize_t{3}});
  auto m = out.mutable_unchecked<2>();
  for (std::size_t i = 0; i < points.size(); ++i) {
    for (int c = 0; c < 3; ++c) m(i, c) = points[i][c];
  }
  return out;
}

int ImageIdOf(const SparseModel& model, const py::object& key) {
  if (py::isinstance<py::str>(key)) {
    const std::string name = key.cast<std::string>();
    const ColmapImage* img = model.FindImage(name);
    if (img == nullptr) throw py::key_error("no image named '" + name + "' in the model");
    return img->id;
  }
  const int id = key.cast<int>();
  if (model.images.count(id) == 0) {
    throw py::key_error("no image with id " + std::to_string(id) + " in the model");
  }
  return id;
}

void BindCore(py::module_& m) {
  py::class_<Camera>(m, "Camera", R"doc(
Pinhole camera, P = K [R^T | -R^T C]: R is the camera-to-world rotation (columns = camera axes
in world coordinates), C the centre in world coordinates; camera axes x right, y down, z forward.
Pixel (i, j) covers [i, i+1) x [j, j+1), its centre is (i + 0.5, j + 0.5). Depth is z-depth.)doc")
      .def(py::init([](const Matrix3d& K, const Matrix3d& R, const Vector3d& C, int width,
                       int height) { return Camera(K, R, C, width, height); }),
           py::arg("K"), py::arg("R"), py::arg("C"), py::arg("width"), py::arg("height"),
           "Validated camera (ValueError naming the field: finite, fx, fy > 0, zero skew, R a "
           "proper rotation, positive size).")
      .def_static("from_intrinsics", &Camera::FromIntrinsics, py::arg("fx"), py::arg("fy"),
                  py::arg("cx"), py::arg("cy"), py::arg("width"), py::arg("height"),
                  py::arg("R") = Matrix3d::Identity(), py::arg("C") = Vector3d::Zero())
      .def_property_readonly("K", &Camera::K, "3x3 intrinsics (copy)")
      .def_property_readonly("R", &Camera::R, "3x3 camera-to-world rotation (copy)")
      .def_property_readonly("C", &Camera::C, "centre in world coordinates (copy)")
      .def_property_readonly("P", &Camera::P, "3x4 projection matrix K [R^T | -R^T C]")
      .def_property_readonly("width", &Camera::width)
      .def_property_readonly("height", &Camera::height)
      .def(
          "project",
          [](const Camera& c, const py::array_t<double>& X) -> py::object {
            if (X.ndim() == 1) {
              if (X.shape(0) != 3) throw py::value_error("project: expected a 3-vector");
              const auto p = c.Project(Vector3d(X.at(0), X.at(1), X.at(2)));
              if (!p) return py::none();
              return py::cast(Vector2d(*p));
            }
            if (X.ndim() != 2 || X.shape(1) != 3) {
              throw py::value_error("project: expected shape (3,) or (N, 3)");
            }
            py::array_t<double> out({X.shape(0), py::ssize_t{2}});
            auto o = out.mutable_unchecked<2>();
            auto x = X.unchecked<2>();
            for (py::ssize_t i = 0; i < X.shape(0); ++i) {
              const auto p = c.Project(Vector3d(x(i, 0), x(i, 1), x(i, 2)));
              o(i, 0) = p ? p->x() : std::nan("");
              o(i, 1) = p ? p->y() : std::nan("");
            }
            return out;
          },
          py::arg("X"),
          "Continuous pixel coordinates of world point(s): (3,) -> (2,) or None when not in "
          "front; (N, 3) -> (N, 2) with NaN rows for points not in front.")
      .def("back_project", &Camera::BackProject, py::arg("pixel"), py::arg("depth"),
           "World point at z-depth `depth` on the ray through continuous pixel `pixel`.")
      .def("scaled", &Camera::Scaled, py::arg("factor"),
           "The camera of the image resized by `factor` (> 0): K scaled, size rounded.")
      .def("resized", &Camera::Resized, py::arg("width"), py::arg("height"))
      .def("__repr__",
           [](const Camera& c) {
             std::ostringstream s;
             s << "Camera(" << c.width() << "x" << c.height() << ", fx=" << c.fx()
               << ", fy=" << c.fy() << ", cx=" << c.cx() << ", cy=" << c.cy() << ", C=["
               << c.C().x() << ", " << c.C().y() << ", " << c.C().z() << "])";
             return s.str();
           })
      .def(py::pickle(
          [](const Camera& c) {
            return py::make_tuple(c.K(), c.R(), c.C(), c.width(), c.height());
          },
          [](const py::tuple& t) {
            return Camera(t[0].cast<Matrix3d>(), t[1].cast<Matrix3d>(), t[2].cast<Vector3d>(),
                          t[3].cast<int>(), t[4].cast<int>());
          }));

  m.def("set_num_threads", &SetDefaultNumThreads, py::arg("num_threads"),
        "Threads used by computations that are given num_threads = 0 (0 restores the hardware "
        "default). Results do not depend on it.");
  m.def("get_num_threads", &DefaultNumThreads, "Threads used when num_threads = 0.");
  m.def(
      "set_log_level", [](const std::string& level) { SetLogLevel(LogLevelFromString(level)); },
      py::arg("level"), "Library log level: 'debug', 'info', 'warning', 'error' or 'off'.");
}

void BindIo(py::module_& m) {
  py::class_<ColmapCamera>(m, "ColmapCamera", "A COLMAP camera (PINHOLE or SIMPLE_PINHOLE).")
      .def_readonly("id", &ColmapCamera::id)
      .def_readonly("model", &ColmapCamera::model)
      .def_readonly("width", &ColmapCamera::width)
      .def_readonly("height", &ColmapCamera::height)
      .def_readonly("params", &ColmapCamera::params);
  py::class_<ColmapImage>(m, "ColmapImage",
                          "A COLMAP image: qvec (w, x, y, z) and tvec map world to camera.")
      .def_readonly("id", &ColmapImage::id)
      .def_readonly("name", &ColmapImage::name)
      .def_readonly("camera_id", &ColmapImage::camera_id)
      .def_readonly("qvec", &ColmapImage::qvec)
      .def_readonly("tvec", &ColmapImage::tvec)
      .def_property_readonly("xys",
                             [](const ColmapImage& img) {
                               py::array_t<double> out(
                                   {static_cast<py::ssize_t>(img.points2d.size()), py::ssize_t{2}});
                               auto o = out.mutable_unchecked<2>();
                               for (std::size_t i = 0; i < img.points2d.size(); ++i) {
                                 o(i, 0) = img.points2d[i].xy.x();
                                 o(i, 1) = img.points2d[i].xy.y();
                               }
                               return out;
                             })
      .def_property_readonly("point3d_ids", [](const ColmapImage& img) {
        py::array_t<std::int64_t> out(static_cast<py::ssize_t>(img.points2d.size()));
        auto o = out.mutable_unchecked<1>();
        for (std::size_t i = 0; i < img.points2d.size(); ++i) o(i) = img.points2d[i].point3d_id;
        return out;
      });
  py::class_<SparseModel>(m, "SparseModel", "A COLMAP sparse model: cameras, images and 3D points.")
      .def(py::init<>())
      .def_readonly("cameras", &SparseModel::cameras, "dict camera id -> ColmapCamera (copy)")
      .def_readonly("images", &SparseModel::images, "dict image id -> ColmapImage (copy)")
      .def_property_readonly(
          "points3d",
          [](const SparseModel& s) {
            std::vector<Eigen::Vector3d> xyz;
            for (const auto& [id, p] : s.points3d) xyz.push_back(p.xyz);
            return PointsToNumpy(xyz);
          },
          "(N, 3) world positions of the 3D points, in id order")
      .def("image_names", &SparseModel::ImageNamesInOrder,
           "Image names in name order (the default acquisition order).")
      .def(
          "camera",
          [](const SparseModel& s, const py::object& key) { return s.CameraOf(ImageIdOf(s, key)); },
          py::arg("image"), "skysweep Camera (K, R, C) of an image given by name or id.")
      .def(
          "points_seen_by",
          [](const SparseModel& s, const py::object& key) {
            return PointsToNumpy(s.PointsSeenBy(ImageIdOf(s, key)));
          },
          py::arg("image"), "(N, 3) world positions of the 3D points an image observes.")
      .def("add_image", &SparseModel::AddImage, py::arg("name"), py::arg("camera"),
           "Adds an image with a PINHOLE camera of its own; returns the image id.")
      .def(
          "write_text",
          [](const SparseModel& s, const std::string& dir) {
            FileCall([&] { WriteSparseModelText(s, dir); });
          },
          py::arg("dir"), "Writes cameras.txt, images.txt, points3D.txt (atomically).")
      .def(
          "write_binary",
          [](const SparseModel& s, const std::string& dir) {
            FileCall([&] { WriteSparseModelBinary(s, dir); });
          },
          py::arg("dir"))
      .def("__repr__", [](const SparseModel& s) {
        return "SparseModel(" + std::to_string(s.cameras.size()) + " cameras, " +
               std::to_string(s.images.size()) + " images, " + std::to_string(s.points3d.size()) +
               " points)";
      });
  m.def(
      "read_model",
      [](const std::string& path) {
        RequirePath(path, "sparse model folder");
        py::gil_scoped_release release;
        return FileCall([&] { return ReadSparseModel(path); });
      },
      py::arg("path"),
      "Reads a COLMAP sparse model folder (text, or binary when the text files are absent), as "
      "`skysweep info` does. OSError naming the file and line when it is missing or invalid.");
}

void BindDepth(py::module_& m) {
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

  py::class_<depth::DepthOptions> o(m, "DepthOptions", R"doc(
Options of the selective multi-view plane-sweep depth engine. Construct with keyword arguments,
e.g. DepthOptions(scale=0.5, min_depth=20, max_depth=200); quality='fast' | 'balanced' |
'accurate' starts from that preset (the other arguments apply over it). Fields (units and ranges as in the
C++ header include/skysweep/depth/depth_options.h); plane_sets is copied on access: assign a new
list to change it.)doc");
  o.def(py::init([](const py::kwargs& kwargs) {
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
   }))
      .def_readwrite("scale", &depth::DepthOptions::scale, "processing scale, (0, 1]")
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
      .def_readwrite("bilinear_sampling", &depth::DepthOptions::bilinear_sampling,
                     "bilinear interpolation of the matching costs between pixels")
      .def_readwrite("matching_upsampling", &depth::DepthOptions::matching_upsampling,
                     "1 or 2: matching images upsampled before Census (half-pixel samples)")
      .def_readwrite("coarse_to_fine", &depth::DepthOptions::coarse_to_fine,
                     "half-resolution sweep of all planes, then a band of planes per pixel")
      .def_readwrite("band_planes", &depth::DepthOptions::band_planes,
                     "coarse_to_fine: narrowest band, a multiple of 16")
      .def_readwrite("max_band_planes", &depth::DepthOptions::max_band_planes,
                     "coarse_to_fine: widest band, a multiple of 16")
      .def("total_planes", &depth::DepthOptions::TotalPlanes)
      .def("validate", &depth::DepthOptions::Validate,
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

  py::class_<PyDepthResult>(m, "DepthResult",
                            "Depth of the reference view at processing scale (options.scale).")
      .def_readonly("depth", &PyDepthResult::depth, "float32 HxW z-depth in metres, 0 = invalid")
      .def_readonly("confidence", &PyDepthResult::confidence, "float32 HxW in [0, 1]")
      .def_readonly("plane_index", &PyDepthResult::plane_index,
                    "float32 HxW winning plane (fractional), -1 outside the RoIs")
      .def_readonly("timings", &PyDepthResult::timings, "dict stage -> milliseconds")
      .def_readonly("roi_area_share", &PyDepthResult::roi_area_share)
      .def_readonly("camera", &PyDepthResult::camera, "reference camera at processing scale");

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

#ifdef SKYSWEEP_HAVE_TORCH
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
  const std::string error = r.Validate();
  if (!error.empty()) throw py::value_error(error);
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
                 const std::string error = d->options.Validate();
                 if (!error.empty()) throw py::value_error(error);
                 d->path = path;
                 py::gil_scoped_release release;
                 d->detector = FileCall([&] {
                   return pipeline::LoadTorchModule("skysweep.Detector").load_detector(path);
                 });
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

void BindSynth(py::module_& m) {
  py::module_ s = m.def_submodule("synth", "Synthetic oblique aerial flights with ground truth.");
  s.def(
      "flight_options", [] { return JsonToPython(json(synth::FlightOptions{})); },
      "The default flight options as a dict (the keyword arguments of render_flight and "
      "write_flight; nested dicts for town, render and rules).");
  s.def(
      "render_flight",
      [](std::uint64_t seed, const py::kwargs& kwargs) {
        const synth::FlightOptions o = FlightOptionsFrom(kwargs);
        std::vector<synth::RenderedFrame> frames;
        {
          py::gil_scoped_release release;
          frames = synth::RenderFlight(o, seed);
        }
        py::list out;
        for (auto& f : frames) out.append(FrameToDict(std::move(f)));
        return out;
      },
      py::arg("seed") = 0,
      "Renders a flight in memory: a list of dicts with name, camera, image (HxWx3 uint8), depth "
      "(HxW float32 z-depth, 0 = nothing hit), instance_mask (HxW uint16) and boxes.");
  s.def(
      "write_flight",
      [](const std::string& out_dir, std::uint64_t seed, const py::kwargs& kwargs) {
        const synth::FlightOptions o = FlightOptionsFrom(kwargs);
        py::gil_scoped_release release;
        FileCall([&] { synth::RunSynthFlight(o, seed, out_dir); });
      },
      py::arg("out_dir"), py::arg("seed") = 0,
      "`skysweep synth flight`: writes images/, sparse/, depth/, masks/, annotations.json and "
      "scene.json into out_dir (atomically).");
  s.def("look_at_camera", &synth::LookAtCamera, py::arg("width"), py::arg("height"),
        py::arg("hfov_deg"), py::arg("target"), py::arg("distance_m"), py::arg("off_nadir_deg"),
        py::arg("azimuth_deg"),
        "Camera at distance_m from target looking at it (off-nadir 0 = straight down).");
}

void BindPipeline(py::module_& m) {
  using pipeline::RunOptions;
  py::class_<RunOptions>(m, "RunOptions", R"doc(
Options of run_sequence (`skysweep run`); construct with keyword arguments. Paths: sparse_dir,
images_dir, out_dir, model_path (empty = shipped model), rois_dir (RoI files instead of the
detector). full = whole image without detection. mask_filter: inside boxes with a building
outline only the outline keeps its depth. depth: DepthOptions (its min/max depth are set
per key-frame). follow: 'off', 'dir' or 'stdin'. city_model (.obj / .gml) and city_transform
(transform.json): change detection against the model (change.json per key-frame, changes.json);
change_options: its options as a JSON text (change/change.h ChangeOptions). resume: continue an
interrupted run into out_dir (its finished key-frames are kept).)doc")
      .def(py::init([](const py::kwargs& kwargs) {
        auto o = std::make_unique<RunOptions>();
        SetFields(py::cast(o.get(), py::return_value_policy::reference), kwargs, "RunOptions");
        return o;
      }))
      .def_readwrite("sparse_dir", &RunOptions::sparse_dir)
      .def_readwrite("images_dir", &RunOptions::images_dir)
      .def_readwrite("out_dir", &RunOptions::out_dir)
      .def_readwrite("resume", &RunOptions::resume)
      .def_readwrite("model_path", &RunOptions::model_path)
      .def_readwrite("rois_dir", &RunOptions::rois_dir)
      .def_readwrite("key_every", &RunOptions::key_every)
      .def_readwrite("detect_every", &RunOptions::detect_every)
      .def_readwrite("new_view_share", &RunOptions::new_view_share)
      .def_readwrite("score_threshold", &RunOptions::score_threshold)
      .def_readwrite("detect_scale", &RunOptions::detect_scale)
      .def_readwrite("full", &RunOptions::full)
      .def_readwrite("compare_full", &RunOptions::compare_full)
      .def_readwrite("mask_filter", &RunOptions::mask_filter)
      .def_property(
          "follow", [](const RunOptions& o) { return FollowToString(o.follow); },
          [](RunOptions& o, const std::string& s) { o.follow = FollowFromString(s); })
      .def_readwrite("follow_idle_timeout_s", &RunOptions::follow_idle_timeout_s)
      .def_readwrite("follow_poll_s", &RunOptions::follow_poll_s)
      .def_readwrite("follow_max_backlog", &RunOptions::follow_max_backlog)
      .def_readwrite("min_depth", &RunOptions::min_depth)
      .def_readwrite("max_depth", &RunOptions::max_depth)
      .def_readwrite("depth", &RunOptions::depth)
      .def_readwrite("num_threads", &RunOptions::num_threads)
      .def_readwrite("write_report", &RunOptions::write_report)
      .def_property(
          "outputs", [](const RunOptions& o) { return o.outputs.ToString(); },
          [](RunOptions& o, const std::string& list) { o.outputs = OutputsFromString(list); },
          "files per key-frame: comma-separated depth, confidence, ply, png, overlay or all")
      .def_readwrite("decode_ahead_frames", &RunOptions::decode_ahead_frames)
      .def_readwrite("background_writes", &RunOptions::background_writes)
      .def_readwrite("city_model", &RunOptions::city_model)
      .def_readwrite("city_transform", &RunOptions::city_transform)
      .def_property(
          "change_options", [](const RunOptions& o) { return nlohmann::json(o.change).dump(); },
          [](RunOptions& o, const std::string& text) {
            o.change = nlohmann::json::parse(text).get<change::ChangeOptions>();
          })
      .def("validate", &RunOptions::Validate)
      .def(py::pickle([](const RunOptions& o) { return py::make_tuple(nlohmann::json(o).dump()); },
                      [](const py::tuple& t) {
                        return nlohmann::json::parse(t[0].cast<std::string>()).get<RunOptions>();
                      }));

  m.def("_run_sequence", &RunSequence, py::arg("options"));

  py::class_<pipeline::KeyFrameJob>(m, "KeyFrameJob", R"doc(
One key-frame of run_sequence at a time (what skysweep.distributed runs as a task): plan() lists
the key-frames, run(index) writes out_dir/<frame>/ with the same bytes run_sequence writes and
returns its summary as JSON text, write_run_files(summaries, total_s) writes summary.json and
report.html. The detector is loaded once per process.)doc")
      .def(py::init([](const RunOptions& o) {
             CheckRunOptions(o);
             py::gil_scoped_release release;
             return FileCall([&] { return std::make_unique<pipeline::KeyFrameJob>(o); });
           }),
           py::arg("options"))
      .def_property_readonly("num_frames", &pipeline::KeyFrameJob::num_frames)
      .def_property_readonly("options", &pipeline::KeyFrameJob::options)
      .def("plan",
           [](const pipeline::KeyFrameJob& job) {
             py::list out;
             for (const auto& t : FileCall([&] { return job.Plan(); })) {
               py::dict d;
               d["name"] = t.name;
               d["index"] = t.index;
               d["views"] = t.views;
               d["out_subdir"] = t.out_subdir;
               out.append(d);
             }
             return out;
           })
      .def(
          "run",
          [](pipeline::KeyFrameJob& job, int index) {
            const int n = job.num_frames();
            if (index < 2 || index + 2 >= n) {  // bad input, not a file problem: ValueError
              throw py::value_error("key-frame index " + std::to_string(index) +
                                    " needs two frames on either side (sequence of " +
                                    std::to_string(n) + " frames)");
            }
            py::gil_scoped_release release;
            return FileCall([&] { return pipeline::KeyFrameSummaryToJson(job.Run(index)); });
          },
          py::arg("index"))
      .def(
          "write_run_files",
          [](pipeline::KeyFrameJob& job, const std::vector<std::string>& summaries,
             double total_s) {
            std::vector<pipeline::KeyFrameSummary> ks;
            for (const auto& s : summaries) ks.push_back(pipeline::KeyFrameSummaryFromJson(s));
            py::gil_scoped_release release;
            FileCall([&] { job.WriteRunFiles(ks, total_s); });
          },
          py::arg("summaries"), py::arg("total_s"));
  m.def("default_model_path", &pipeline::DefaultModelPath,
        "The shipped detector model ($SKYSWEEP_MODEL first); empty when none is found.");
}

}  // namespace
}  // namespace skysweep::python

PYBIND11_MODULE(_skysweep, m) {
  using namespace skysweep::python;
  m.doc() = "skysweep: building-aware selective multi-view plane-sweep depth (C++ core).";
  // The program's allocator policy for the whole Python process (core/allocator.h).
  const skysweep::AllocatorPolicy policy = skysweep::TuneAllocator();
  m.def(
      "allocator_policy",
      [policy]() {
        py::dict d;
        d["tuned"] = policy.tuned;
        d["reason"] = policy.reason;
        return d;
      },
      "Whether importing skysweep raised glibc's malloc thresholds (and why not, when not); "
      "set SKYSWEEP_MALLOC=system before the import to keep glibc's defaults.");
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const FileError& e) {
      PyErr_SetString(PyExc_OSError, e.what());
    } catch (const skysweep::InputError& e) {
      PyErr_SetString(PyExc_ValueError, e.what());
    } catch (const skysweep::Error& e) {
      PyErr_SetString(PyExc_RuntimeError, e.what());
    }
  });
  BindCore(m);
  BindIo(m);
  BindDepth(m);
  BindDetect(m);
  BindSynth(m);
  BindPipeline(m);
#ifdef SKYSWEEP_VERSION
  m.attr("__version__") = SKYSWEEP_VERSION;
#endif
}
