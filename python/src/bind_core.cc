// Python bindings of the core module: Camera (with pickling), the default thread count and the
// library log level.
#include <cmath>
#include <sstream>
#include <string>

#include "bindings.h"
#include "skysweep/core/camera.h"
#include "skysweep/core/logging.h"
#include "skysweep/core/parallel.h"

namespace skysweep::python {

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

}  // namespace skysweep::python
