// Helpers shared by the binding files of skysweep._skysweep (convert.h).
#include "convert.h"

#include <filesystem>
#include <system_error>

namespace skysweep::python {

using nlohmann::json;

void RequirePath(const std::string& path, const char* what) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) {
    throw FileError(path + ": no such " + what);
  }
}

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

py::dict TimingsToDict(const StageTimings& t) {
  py::dict d;
  for (const auto& [stage, ms] : t.stages) d[py::str(stage)] = ms;
  return d;
}

void SetFields(py::object self, const py::kwargs& kwargs, const char* type_name) {
  for (const auto& [key, value] : kwargs) {
    const std::string name = py::str(key);
    if (!py::hasattr(self, key)) {
      throw py::value_error(std::string(type_name) + ": unknown field '" + name + "'");
    }
    self.attr(key) = value;
  }
}

py::object JsonToPython(const json& j) {
  return py::module_::import("json").attr("loads")(j.dump());
}

}  // namespace skysweep::python
