// Helpers shared by the binding files of skysweep._skysweep: file errors (raised as OSError),
// numpy <-> images, stage timings, keyword-argument fields and JSON.
// Every binding file includes the pybind11 type casters through this header: pybind11 needs the
// same casters for a type in every translation unit that converts it.
#pragma once

#include <pybind11/eigen.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>
#include <pybind11/stl/filesystem.h>

#include <cstdint>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "skysweep/core/error.h"
#include "skysweep/core/image.h"
#include "skysweep/core/timer.h"

namespace py = pybind11;

namespace skysweep::python {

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

// FileError "<path>: no such <what>" when nothing exists at `path`.
void RequirePath(const std::string& path, const char* what);

// ---------------------------------------------------------------------------------------------
// numpy <-> images

// An input image as a view; `keep` holds the array (the original or a contiguous copy) alive.
struct InputImage {
  py::array keep;
  ImageView<const std::uint8_t> view;
};

// ValueError naming `what` unless `obj` is a uint8 array of shape HxW, HxWx1 or HxWx3.
InputImage AsImage(const py::handle& obj, const std::string& what);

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

// dict stage -> milliseconds.
py::dict TimingsToDict(const StageTimings& t);

// Sets the attributes of `self` from keyword arguments (ValueError for unknown names).
void SetFields(py::object self, const py::kwargs& kwargs, const char* type_name);

// The JSON value as Python objects (dict, list, str, int, float, bool, None).
py::object JsonToPython(const nlohmann::json& j);

}  // namespace skysweep::python
