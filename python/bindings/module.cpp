// The Python module `magrec` (pybind11): errors mapped to Python exceptions with the CLI's
// messages, the version, and the bindings of each layer (orbit.cpp, field.cpp, simulate.cpp; the
// fit's result in result.cpp, sessions and fit() in session.cpp). Import from the build tree with
// PYTHONPATH=build/python.
#include <pybind11/pybind11.h>

#include "magrec/core/error.hpp"
#include "magrec/version.hpp"

namespace py = pybind11;

namespace magrec::python {
void define_orbit(py::module_& m);
void define_field(py::module_& m);
void define_simulate(py::module_& m);
void define_result(py::module_& m);
void define_session(py::module_& m);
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
  magrec::python::define_simulate(m);
  magrec::python::define_result(m);
  magrec::python::define_session(m);
}
