// The `skysweep` Python extension (skysweep._skysweep): bindings mirroring the library modules
// core, io, depth, detect, synth and pipeline. numpy in and out; images cross as views where the
// layout allows (uint8, rows of interleaved channels), otherwise as one contiguous copy.
// Errors: InputError -> ValueError, file problems -> OSError, other skysweep errors ->
// RuntimeError, all with the library's one-line message; a ValueError from an InputError has
// .field (the option field at fault, "" when none) and .detail (the message without the field).
// The GIL is released while computing.
#include <pybind11/pybind11.h>

#include "bindings.h"
#include "skysweep/core/allocator.h"
#include "skysweep/core/error.h"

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
        d["heap_huge_page_bytes"] = policy.heap_huge_page_bytes;
        return d;
      },
      "Whether importing skysweep raised glibc's malloc thresholds (and why not, when not) and how "
      "much of the heap it advised as transparent huge pages; "
      "set SKYSWEEP_MALLOC=system before the import to keep glibc's defaults.");
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const FileError& e) {
      PyErr_SetString(PyExc_OSError, e.what());
    } catch (const skysweep::InputError& e) {
      py::object error = py::reinterpret_borrow<py::object>(PyExc_ValueError)(e.what());
      error.attr("field") = py::str(e.field().data(), e.field().size());
      error.attr("detail") = py::str(e.detail().data(), e.detail().size());
      PyErr_SetObject(PyExc_ValueError, error.ptr());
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
