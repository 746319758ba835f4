// Internal header of the skysweep._skysweep extension: one Bind* function per library module,
// each adding that module's classes and functions to the extension module `m` (module.cc calls
// them in dependency order), and the helpers the binding files share (convert.h).
#pragma once

#include <pybind11/pybind11.h>

#include "convert.h"

namespace skysweep::python {

void BindCore(py::module_& m);      // bind_core.cc
void BindIo(py::module_& m);        // bind_io.cc
void BindDepth(py::module_& m);     // bind_depth.cc
void BindDetect(py::module_& m);    // bind_detect.cc
void BindSynth(py::module_& m);     // bind_synth.cc
void BindPipeline(py::module_& m);  // bind_pipeline.cc

}  // namespace skysweep::python
