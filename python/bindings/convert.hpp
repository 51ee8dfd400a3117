// Conversions shared by the Python bindings: times given from Python (ISO-8601 UTC strings or
// numpy datetime64, scalar or array) to UtcInstant, and small numpy helpers. No GIL release here:
// everything in this file touches Python objects.
#pragma once

#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cstdint>
#include <string>
#include <vector>

#include "magrec/time/utc_instant.hpp"

namespace magrec::python {

namespace py = pybind11;

// Times from Python, flattened, with the shape they came in (empty for a scalar).
struct Instants {
  std::vector<UtcInstant> values;
  std::vector<py::ssize_t> shape;
};

// `what` names the argument in error messages (InputError "times[3]: ...").
Instants to_instants(const py::handle& times, const char* what);

// True when `obj` is a number or an array of numbers (not strings, not datetime64).
bool is_numeric(const py::handle& obj);

// numpy.datetime64 (ns) for an instant.
py::object to_datetime64(const UtcInstant& t);
// Arrays of instants: datetime64[ns], and float seconds since 1970-01-01T00:00:00 UTC.
py::array to_datetime64_array(const std::vector<UtcInstant>& t);
py::array_t<double> to_unix_seconds_array(const std::vector<UtcInstant>& t);

// Times given as ISO-8601 strings, datetime64 or numbers of seconds since 1970-01-01T00:00:00 UTC
// (unix time, no leap seconds). Unix seconds are rounded to the microsecond: a double near 1.4e9
// is spaced 2.4e-7 s apart, so ns cannot be represented, and any time that was a whole
// microsecond is recovered exactly.
Instants to_instants_any(const py::handle& times, const char* what);

// A new float64 array of shape `shape` + `tail`, copied from `data` (row-major).
py::array_t<double> make_array(const std::vector<double>& data, std::vector<py::ssize_t> shape,
                               const std::vector<py::ssize_t>& tail);

}  // namespace magrec::python
