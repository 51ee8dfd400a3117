// The Python module `magrec` (pybind11): errors mapped to Python exceptions with the CLI's
// messages, the version, and the bindings of each layer (orbit.cpp, field.cpp). Import from the
// build tree with PYTHONPATH=build/python.
#include <pybind11/pybind11.h>

#include "magrec/core/error.hpp"
#include "magrec/version.hpp"

namespace py = pybind11;

namespace magrec::python {
void define_orbit(py::module_& m);
void define_field(py::module_& m);
// Still to come (issue 15, item 2), once the library's pipeline API exists: simulate(),
// Session.from_files / from_arrays and fit() returning parameters, covariance, diagnostics and
// motion, with the GIL released during the fit. They go in python/bindings/pipeline.cpp, with a
// define_pipeline(m) called below.
}  // namespace magrec::python

PYBIND11_MODULE(magrec, m) {
  m.doc() = "magrec: reconstruction of uncontrolled satellite rotation from magnetometer data and TLE orbits";
  m.attr("__version__") = magrec::kVersionString;

  // InputError -> magrec.InputError (a ValueError): str(e) is the message the CLI prints after
  // "magrec: error: ". NumericalError (e.g. SGP4 decay) -> magrec.NumericalError (a RuntimeError).
  py::register_exception<magrec::InputError>(m, "InputError", PyExc_ValueError);
  py::register_exception<magrec::NumericalError>(m, "NumericalError", PyExc_RuntimeError);

  magrec::python::define_orbit(m);
  magrec::python::define_field(m);
}
