// The Python module `magrec` (pybind11): errors mapped to Python exceptions with the CLI's
// messages, the version, and the bindings of each layer (orbit.cpp, field.cpp, simulate.cpp; the
// fit's result in result.cpp, sessions and fit() in session.cpp). Import from the build tree with
// PYTHONPATH=build/python.
#include <pybind11/pybind11.h>

#include <cstring>
#include <exception>

#include "magrec/core/error.hpp"
#include "magrec/version.hpp"

namespace py = pybind11;

namespace {

// The Python types of magrec's errors (owned by the module, alive as long as it is).
PyObject* input_error_type = nullptr;
PyObject* numerical_error_type = nullptr;

void raise_with_message(PyObject* type, const char* message) {
  PyObject* text = PyUnicode_DecodeUTF8(message, static_cast<Py_ssize_t>(std::strlen(message)), "backslashreplace");
  PyErr_SetObject(type, text);
  Py_XDECREF(text);
}

}  // namespace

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
  input_error_type = py::register_exception<magrec::InputError>(m, "InputError", PyExc_ValueError).ptr();
  numerical_error_type = py::register_exception<magrec::NumericalError>(m, "NumericalError", PyExc_RuntimeError).ptr();
  // A message may quote bytes of the input that are not UTF-8 (a binary file's header): pybind11's
  // own translation would then raise with an empty message. Such bytes become \xNN instead.
  py::register_exception_translator([](std::exception_ptr error) {
    try {
      if (error) std::rethrow_exception(error);
    } catch (const magrec::InputError& e) {
      raise_with_message(input_error_type, e.what());
    } catch (const magrec::NumericalError& e) {
      raise_with_message(numerical_error_type, e.what());
    }
  });

  magrec::python::define_orbit(m);
  magrec::python::define_field(m);
  magrec::python::define_simulate(m);
  magrec::python::define_result(m);
  magrec::python::define_session(m);
}
