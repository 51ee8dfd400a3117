// Python bindings of the orbit layer: magrec.Tle (parsing, the element fields) and
// magrec.propagate / magrec.propagate_minutes (SGP4, TEME position km and velocity km/s as numpy
// arrays). The propagation loop runs without the GIL.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <string>
#include <vector>

#include "convert.hpp"
#include "magrec/core/error.hpp"
#include "magrec/orbit/sgp4.hpp"
#include "magrec/orbit/tle.hpp"

namespace magrec::python {

namespace {

GravityModel gravity_from(const std::string& name) {
  if (name == "wgs72") return GravityModel::kWgs72;
  if (name == "wgs72old") return GravityModel::kWgs72Old;
  if (name == "wgs84") return GravityModel::kWgs84;
  throw InputError(InputLocation{"", 0, "gravity"}, "unknown gravity model '" + name + "' (wgs72, wgs72old, wgs84)");
}

OpsMode opsmode_from(const std::string& name) {
  if (name == "i") return OpsMode::kImproved;
  if (name == "a") return OpsMode::kAfspc;
  throw InputError(InputLocation{"", 0, "opsmode"}, "unknown SGP4 mode '" + name + "' (i, a)");
}

// Propagates at every minutes-since-epoch value; returns (r_teme_km, v_teme_km_s) shaped
// `shape` + (3,).
py::tuple propagate_at(const Tle& tle, const std::vector<double>& minutes, const std::vector<py::ssize_t>& shape,
                       const std::string& gravity, const std::string& opsmode) {
  const Sgp4 sgp4(tle, gravity_from(gravity), opsmode_from(opsmode));
  std::vector<double> r(3 * minutes.size()), v(3 * minutes.size());
  {
    py::gil_scoped_release no_gil;
    for (std::size_t i = 0; i < minutes.size(); ++i) {
      const TemeState s = sgp4.propagate_minutes(minutes[i]);
      for (int k = 0; k < 3; ++k) {
        r[3 * i + static_cast<std::size_t>(k)] = s.r_km[k];
        v[3 * i + static_cast<std::size_t>(k)] = s.v_km_s[k];
      }
    }
  }
  return py::make_tuple(make_array(r, shape, {3}), make_array(v, shape, {3}));
}

}  // namespace

void define_orbit(py::module_& m) {
  py::class_<Tle>(m, "Tle", R"(A two-line element set (units of the TLE format: deg, rev/day, 1/Earth radii).

Create with Tle.parse(text), Tle.read(path) (lists of every set) or Tle.from_lines(line1, line2).)")
      .def_static(
          "parse", [](const std::string& text, const std::string& source) { return parse_tle_text(text, source); },
          py::arg("text"), py::arg("source") = "<string>",
          "Every set in a text (2-line or 3-line sets, '#' comments); raises magrec.InputError naming line and column.")
      .def_static(
          "read", [](const std::string& path) { return read_tle_file(path); }, py::arg("path"), "Every set in a file.")
      .def_static(
          "from_lines",
          [](const std::string& line1, const std::string& line2, const std::string& name) {
            return parse_tle(line1, line2, "<string>", 1, name);
          },
          py::arg("line1"), py::arg("line2"), py::arg("name") = "", "One set from its two element lines.")
      .def_readonly("name", &Tle::name)
      .def_readonly("catalog_number", &Tle::catalog_number)
      .def_readonly("satnum", &Tle::satnum)
      .def_readonly("classification", &Tle::classification)
      .def_readonly("international_designator", &Tle::international_designator)
      .def_readonly("epoch_year", &Tle::epoch_year)
      .def_readonly("epoch_day", &Tle::epoch_day)
      .def_property_readonly(
          "epoch", [](const Tle& t) { return to_datetime64(t.epoch); }, "The epoch, numpy.datetime64 [ns] UTC.")
      .def_property_readonly(
          "epoch_iso", [](const Tle& t) { return t.epoch.iso8601(9); }, "The epoch, ISO-8601 UTC to the ns.")
      .def_readonly("ndot_rev_per_day2", &Tle::ndot_rev_per_day2)
      .def_readonly("nddot_rev_per_day3", &Tle::nddot_rev_per_day3)
      .def_readonly("bstar_per_earth_radius", &Tle::bstar_per_earth_radius)
      .def_readonly("ephemeris_type", &Tle::ephemeris_type)
      .def_readonly("element_set_number", &Tle::element_set_number)
      .def_readonly("inclination_deg", &Tle::inclination_deg)
      .def_readonly("raan_deg", &Tle::raan_deg)
      .def_readonly("eccentricity", &Tle::eccentricity)
      .def_readonly("arg_perigee_deg", &Tle::arg_perigee_deg)
      .def_readonly("mean_anomaly_deg", &Tle::mean_anomaly_deg)
      .def_readonly("mean_motion_rev_per_day", &Tle::mean_motion_rev_per_day)
      .def_readonly("revolution_number", &Tle::revolution_number)
      .def_readonly("line1", &Tle::line1)
      .def_readonly("line2", &Tle::line2)
      .def_readonly("source", &Tle::source)
      .def_readonly("line_number", &Tle::line_number)
      .def("__repr__", [](const Tle& t) {
        return "<magrec.Tle " + (t.name.empty() ? t.catalog_number : t.name + " (" + t.catalog_number + ")") +
               " epoch " + t.epoch.iso8601(3) + ">";
      });

  m.def(
      "propagate",
      [](const Tle& tle, const py::object& times, const std::string& gravity, const std::string& opsmode) {
        const Instants t = to_instants(times, "times");
        std::vector<double> minutes;
        minutes.reserve(t.values.size());
        for (const UtcInstant& u : t.values) minutes.push_back(u.seconds_since(tle.epoch) / 60.0);
        return propagate_at(tle, minutes, t.shape, gravity, opsmode);
      },
      py::arg("tle"), py::arg("times"), py::kw_only(), py::arg("gravity") = "wgs72", py::arg("opsmode") = "i",
      R"(SGP4/SDP4 state at UTC times.

times: an ISO-8601 UTC string, a numpy datetime64, or an array of either.
gravity: "wgs72" (default, as TLEs are fitted), "wgs72old" or "wgs84"; opsmode: "i" (improved) or "a" (AFSPC).
Returns (r_teme_km, v_teme_km_s): arrays of shape times.shape + (3,), TEME position [km] and velocity [km/s].
Raises magrec.InputError for bad times, magrec.NumericalError when SGP4 fails (e.g. decay).)");

  m.def(
      "propagate_minutes",
      [](const Tle& tle, const py::array_t<double, py::array::c_style | py::array::forcecast>& minutes,
         const std::string& gravity, const std::string& opsmode) {
        std::vector<py::ssize_t> shape(minutes.shape(), minutes.shape() + minutes.ndim());
        std::vector<double> flat(minutes.data(), minutes.data() + minutes.size());
        return propagate_at(tle, flat, shape, gravity, opsmode);
      },
      py::arg("tle"), py::arg("minutes"), py::kw_only(), py::arg("gravity") = "wgs72", py::arg("opsmode") = "i",
      "As propagate(), at times given in minutes since the TLE epoch (a number or an array).");
}

}  // namespace magrec::python
