// Time and array conversions of the Python bindings (see convert.hpp).
#include "convert.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "magrec/core/error.hpp"

namespace magrec::python {

namespace {
// 1970-01-01 to 2000-01-01: 10 957 days of 86 400 s (numpy's datetime64 counts no leap seconds,
// like UtcInstant).
constexpr std::int64_t kNsFrom1970To2000 = 946'684'800LL * 1'000'000'000LL;
}  // namespace

Instants to_instants(const py::handle& times, const char* what) {
  const py::module_ np = py::module_::import("numpy");
  const py::array array = np.attr("asarray")(times);
  Instants out;
  for (py::ssize_t i = 0; i < array.ndim(); ++i) out.shape.push_back(array.shape(i));
  const char kind = array.dtype().kind();
  const py::array flat = array.attr("ravel")();
  const auto n = static_cast<std::size_t>(flat.size());
  out.values.reserve(n);
  if (kind == 'M') {
    const py::array_t<std::int64_t> ns = flat.attr("astype")("datetime64[ns]").attr("view")("int64");
    const auto view = ns.unchecked<1>();
    const std::int64_t nat = std::numeric_limits<std::int64_t>::min();
    for (py::ssize_t i = 0; i < view.shape(0); ++i) {
      if (view(i) == nat)
        throw InputError(InputLocation{"", 0, std::string(what) + "[" + std::to_string(i) + "]"}, "time is NaT");
      out.values.push_back(UtcInstant::from_ns_since_2000(view(i) - kNsFrom1970To2000));
    }
    return out;
  }
  if (kind != 'U' && kind != 'S' && kind != 'O')
    throw InputError(InputLocation{"", 0, what},
                     "expected ISO-8601 UTC strings or numpy datetime64 values, got an array of dtype " +
                         py::str(array.dtype()).cast<std::string>());
  py::ssize_t i = 0;
  for (const py::handle item : flat) {
    const std::string field = out.shape.empty() ? std::string(what) : std::string(what) + "[" + std::to_string(i) + "]";
    if (!py::isinstance<py::str>(item) && !py::isinstance<py::bytes>(item))
      throw InputError(InputLocation{"", 0, field},
                       "expected an ISO-8601 UTC string, got " + py::str(py::type::of(item)).cast<std::string>());
    try {
      out.values.push_back(UtcInstant::parse(item.cast<std::string>()));
    } catch (const InputError& e) {
      throw InputError(InputLocation{"", 0, field}, e.description());
    }
    ++i;
  }
  return out;
}

bool is_numeric(const py::handle& obj) {
  const py::module_ np = py::module_::import("numpy");
  const char kind = np.attr("asarray")(obj).attr("dtype").attr("kind").cast<char>();
  return kind == 'f' || kind == 'i' || kind == 'u';
}

py::object to_datetime64(const UtcInstant& t) {
  const py::module_ np = py::module_::import("numpy");
  return np.attr("datetime64")(t.ns_since_2000() + kNsFrom1970To2000, "ns");
}

py::array to_datetime64_array(const std::vector<UtcInstant>& t) {
  py::array_t<std::int64_t> ns(static_cast<py::ssize_t>(t.size()));
  std::int64_t* out = ns.mutable_data();
  for (std::size_t i = 0; i < t.size(); ++i) out[i] = t[i].ns_since_2000() + kNsFrom1970To2000;
  return ns.attr("view")("datetime64[ns]");
}

py::array_t<double> to_unix_seconds_array(const std::vector<UtcInstant>& t) {
  py::array_t<double> s(static_cast<py::ssize_t>(t.size()));
  double* out = s.mutable_data();
  // Whole seconds and the fraction separately: the sum is then the double nearest the time.
  for (std::size_t i = 0; i < t.size(); ++i) {
    const std::int64_t ns = t[i].ns_since_2000() + kNsFrom1970To2000;
    const std::int64_t whole = ns >= 0 ? ns / 1'000'000'000 : -((-ns + 999'999'999) / 1'000'000'000);
    out[i] = static_cast<double>(whole) + static_cast<double>(ns - whole * 1'000'000'000) * 1e-9;
  }
  return s;
}

Instants to_instants_any(const py::handle& times, const char* what) {
  if (!is_numeric(times)) return to_instants(times, what);
  const py::module_ np = py::module_::import("numpy");
  const py::array array = np.attr("asarray")(times, "float64");
  Instants out;
  for (py::ssize_t i = 0; i < array.ndim(); ++i) out.shape.push_back(array.shape(i));
  const py::array_t<double, py::array::c_style | py::array::forcecast> flat = array.attr("ravel")();
  const double* s = flat.data();
  for (py::ssize_t i = 0; i < flat.size(); ++i) {
    // |t| <= 9e9 s (years 1685-2255) keeps the microseconds exact in a double and the ns in an int64.
    if (!std::isfinite(s[i]) || std::abs(s[i]) > 9e9)
      throw InputError(
          InputLocation{"", 0,
                        out.shape.empty() ? std::string(what) : std::string(what) + "[" + std::to_string(i) + "]"},
          "not a finite unix time in seconds");
    const auto us = static_cast<std::int64_t>(std::llround(s[i] * 1e6));
    out.values.push_back(UtcInstant::from_ns_since_2000(us * 1000 - kNsFrom1970To2000));
  }
  return out;
}

py::array_t<double> make_array(const std::vector<double>& data, std::vector<py::ssize_t> shape,
                               const std::vector<py::ssize_t>& tail) {
  shape.insert(shape.end(), tail.begin(), tail.end());
  py::array_t<double> out(shape);
  std::copy(data.begin(), data.end(), out.mutable_data());
  return out;
}

}  // namespace magrec::python
