// Python binding of the field layer: magrec.igrf(time, lat_deg, lon_deg, alt_km | radius_km=...),
// the IGRF-14 main field X (north), Y (east), Z (down) in nT, scalar or vectorised with numpy
// broadcasting, as `magrec field` computes it. The synthesis loop runs without the GIL.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cmath>
#include <string>
#include <vector>

#include "convert.hpp"
#include "magrec/core/angle_units.hpp"
#include "magrec/core/error.hpp"
#include "magrec/field/igrf.hpp"

namespace magrec::python {

namespace {

std::string element(const char* what, std::size_t i, bool scalar) {
  return scalar ? std::string(what) : std::string(what) + "[" + std::to_string(i) + "]";
}

}  // namespace

void define_field(py::module_& m) {
  m.def(
      "igrf",
      [](const py::object& time, const py::object& lat_deg, const py::object& lon_deg, const py::object& alt_km,
         const py::object& radius_km) {
        if (alt_km.is_none() == radius_km.is_none())
          throw InputError(InputLocation{"", 0, "alt_km"},
                           "give exactly one of alt_km (WGS-84 geodetic) or radius_km (geocentric)");
        const bool geocentric = !radius_km.is_none();
        const py::module_ np = py::module_::import("numpy");
        // Dates as decimal years: numbers are taken as decimal years already.
        py::array years;
        if (is_numeric(time)) {
          years = np.attr("asarray")(time, "float64");
        } else {
          const Instants t = to_instants(time, "time");
          std::vector<double> y;
          y.reserve(t.values.size());
          for (const UtcInstant& u : t.values) y.push_back(u.decimal_year());
          years = make_array(y, t.shape, {});
        }
        const py::tuple b = np.attr("broadcast_arrays")(years, np.attr("asarray")(lat_deg, "float64"),
                                                        np.attr("asarray")(lon_deg, "float64"),
                                                        np.attr("asarray")(geocentric ? radius_km : alt_km, "float64"));
        const py::array shape_source = b[0];
        std::vector<py::ssize_t> shape(shape_source.shape(), shape_source.shape() + shape_source.ndim());
        std::vector<std::vector<double>> in(4);
        for (std::size_t k = 0; k < 4; ++k) {
          const py::array_t<double, py::array::c_style | py::array::forcecast> a = np.attr("ascontiguousarray")(b[k]);
          in[k].assign(a.data(), a.data() + a.size());
        }
        const std::size_t n = in[0].size();
        const bool scalar = shape.empty();
        const IgrfModel& model = IgrfModel::igrf14();
        std::vector<double> out(3 * n);
        {
          py::gil_scoped_release no_gil;
          for (std::size_t i = 0; i < n; ++i) {
            const double lat = in[1][i], lon = in[2][i], h = in[3][i];
            if (!std::isfinite(lat) || std::abs(lat) > 90.0)
              throw InputError(InputLocation{"", 0, element("lat_deg", i, scalar)},
                               "latitude " + std::to_string(lat) + " is outside [-90, 90] deg");
            if (!std::isfinite(lon))
              throw InputError(InputLocation{"", 0, element("lon_deg", i, scalar)}, "longitude is not a finite number");
            if (!std::isfinite(h))
              throw InputError(InputLocation{"", 0, element(geocentric ? "radius_km" : "alt_km", i, scalar)},
                               "not a finite number");
            // at() rejects a date outside the table's range (InputError).
            const IgrfSnapshot snap = model.at(in[0][i]);
            const LocalField f = geocentric ? snap.field_geocentric(h, (90.0 - lat) * kRadPerDeg, lon * kRadPerDeg)
                                            : snap.field_geodetic(GeodeticPoint{lat * kRadPerDeg, lon * kRadPerDeg, h});
            out[3 * i] = f.x_nT;
            out[3 * i + 1] = f.y_nT;
            out[3 * i + 2] = f.z_nT;
          }
        }
        return make_array(out, shape, {3});
      },
      py::arg("time"), py::arg("lat_deg"), py::arg("lon_deg"), py::arg("alt_km") = py::none(), py::kw_only(),
      py::arg("radius_km") = py::none(),
      R"(IGRF-14 main field [nT]: array (..., 3) of X (north), Y (east), Z (down).

time: ISO-8601 UTC string(s), numpy datetime64, or decimal year(s) as numbers.
Geodetic input (WGS-84 latitude lat_deg, east longitude lon_deg, height alt_km above the ellipsoid)
gives components in the local geodetic frame; geocentric input (radius_km=..., lat_deg geocentric)
in the local geocentric frame, as the official IGRF programs and `magrec field` do. The arguments
broadcast against each other like numpy arrays. Raises magrec.InputError outside 1900.0-2030.0.)");
}

}  // namespace magrec::python
