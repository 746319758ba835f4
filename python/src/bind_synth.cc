// Python bindings of the synth module (the submodule skysweep.synth): flight options,
// render_flight, write_flight and look_at_camera.
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "bindings.h"
#include "skysweep/synth/synth.h"

namespace skysweep::python {
namespace {

using nlohmann::json;

json JsonFromPython(const py::object& obj) {
  const std::string text = py::module_::import("json").attr("dumps")(obj).cast<std::string>();
  return json::parse(text);
}

synth::FlightOptions FlightOptionsFrom(const py::kwargs& kwargs) {
  json j = synth::FlightOptions{};
  j.merge_patch(JsonFromPython(kwargs));
  synth::FlightOptions o;
  try {
    o = j.get<synth::FlightOptions>();
  } catch (const json::exception& e) {
    throw py::value_error(std::string("flight options: ") + e.what());
  }
  ThrowIfInvalid(o.Validate());  // ValueError with .field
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

}  // namespace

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

}  // namespace skysweep::python
