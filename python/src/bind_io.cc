// Python bindings of the io module: the COLMAP sparse model (ColmapCamera, ColmapImage,
// SparseModel) and read_model.
#include <cstdint>
#include <string>
#include <vector>

#include "bindings.h"
#include "skysweep/io/sparse_model.h"

namespace skysweep::python {
namespace {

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

void BindColmapCamera(py::module_& m) {
  py::class_<ColmapCamera>(m, "ColmapCamera", "A COLMAP camera (PINHOLE or SIMPLE_PINHOLE).")
      .def_readonly("id", &ColmapCamera::id)
      .def_readonly("model", &ColmapCamera::model)
      .def_readonly("width", &ColmapCamera::width)
      .def_readonly("height", &ColmapCamera::height)
      .def_readonly("params", &ColmapCamera::params);
}

void BindColmapImage(py::module_& m) {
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
}

void BindSparseModel(py::module_& m) {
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
}

}  // namespace

void BindIo(py::module_& m) {
  BindColmapCamera(m);
  BindColmapImage(m);
  BindSparseModel(m);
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

}  // namespace skysweep::python
