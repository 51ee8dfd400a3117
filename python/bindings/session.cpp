// Python bindings of a measurement session and of the fit: magrec.Session.from_files /
// from_arrays (every check `magrec fit` makes, with its messages) and magrec.fit(session, ...)
// with the options of `magrec fit`, returning a magrec.Reconstruction (result.cpp). Python
// arguments are converted here; the checks, the search and the fit run without the GIL
// (session_bridge.hpp). Units: h in nT (device frame D), times UTC.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <fstream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "convert.hpp"
#include "magrec/core/error.hpp"
#include "magrec/io/fit_config.hpp"
#include "magrec/io/measurements_csv.hpp"
#include "magrec/orbit/tle.hpp"
#include "result.hpp"
#include "session_bridge.hpp"

namespace magrec::python {

namespace {

// What a session built from arrays, and its element sets given as text, are called in messages.
constexpr const char* kArraysSource = "<arrays>";
constexpr const char* kTleTextSource = "<tle>";

std::string path_string(const py::handle& path) { return py::str(py::module_::import("os").attr("fspath")(path)); }

std::optional<UtcInstant> optional_instant(const py::object& value, const char* what) {
  if (value.is_none()) return std::nullopt;
  const Instants t = to_instants_any(value, what);
  if (!t.shape.empty() || t.values.size() != 1)
    throw InputError(InputLocation{"", 0, what}, "expected one time (an ISO-8601 UTC string, datetime64 or unix seconds)");
  return t.values.front();
}

// The element sets of from_arrays: a text of one or more sets, its lines, a magrec.Tle or a list of them.
std::pair<std::vector<Tle>, std::string> element_sets(const py::object& tle) {
  if (py::isinstance<Tle>(tle)) return {{tle.cast<Tle>()}, kTleTextSource};
  if (py::isinstance<py::str>(tle)) return {parse_tle_text(tle.cast<std::string>(), kTleTextSource), kTleTextSource};
  if (py::isinstance<py::list>(tle) || py::isinstance<py::tuple>(tle)) {
    const py::sequence items = tle.cast<py::sequence>();
    if (items.size() > 0 && py::isinstance<Tle>(items[0])) return {tle.cast<std::vector<Tle>>(), kTleTextSource};
    std::string text;
    for (const py::handle line : items) text += py::str(line).cast<std::string>() + "\n";
    return {parse_tle_text(text, kTleTextSource), kTleTextSource};
  }
  throw InputError(InputLocation{"", 0, "tle"}, "expected TLE text, a list of its lines, a magrec.Tle or a list of them");
}

// Rows of (N, 3) readings and their times, checked as the CSV reader checks a file's rows.
MeasurementSeries series_from_arrays(const py::object& times, const py::object& h_device_nT) {
  const py::array h = py::module_::import("numpy").attr("asarray")(h_device_nT, "float64");
  if (h.ndim() != 2 || h.shape(1) != 3) {
    std::string shape = "(";
    for (py::ssize_t i = 0; i < h.ndim(); ++i) shape += (i ? ", " : "") + std::to_string(h.shape(i));
    throw InputError(InputLocation{"", 0, "h_device_nT"}, "expected an array of shape (N, 3), got " + shape +
                                                              (h.ndim() == 1 ? ",)" : ")"));
  }
  const Instants t = to_instants_any(times, "times");
  const auto n = static_cast<std::size_t>(h.shape(0));
  if (t.shape.size() != 1 || t.values.size() != n)
    throw InputError(InputLocation{"", 0, "times"},
                     std::to_string(t.values.size()) + " values for " + std::to_string(n) + " rows of h_device_nT");
  const py::array_t<double, py::array::c_style | py::array::forcecast> rows(h);
  const auto view = rows.unchecked<2>();
  MeasurementSeries m;
  m.source = kArraysSource;
  m.time = t.values;
  m.h_device_nT.resize(3, static_cast<Eigen::Index>(n));
  for (std::size_t k = 0; k < n; ++k) {
    for (int i = 0; i < 3; ++i) {
      const double v = view(static_cast<py::ssize_t>(k), i);
      if (!std::isfinite(v))
        throw InputError(InputLocation{"", 0, "h_device_nT[" + std::to_string(k) + ", " + std::to_string(i) + "]"},
                         "not a finite number");
      m.h_device_nT(i, static_cast<Eigen::Index>(k)) = v;
    }
    if (k > 0 && !(m.time[k - 1] < m.time[k]))
      throw InputError(InputLocation{"", 0, "times[" + std::to_string(k) + "]"},
                       m.time[k].iso8601(6) + " does not follow times[" + std::to_string(k - 1) + "] = " +
                           m.time[k - 1].iso8601(6) + ": times must increase");
  }
  return m;
}

FitConfig config_with_interval(const py::object& config, const py::object& from, const py::object& to) {
  FitConfig c = config.is_none() ? FitConfig{} : read_fit_config(path_string(config));
  if (auto f = optional_instant(from, "from_")) c.from = f;
  if (auto t = optional_instant(to, "to")) c.to = t;
  return c;
}

std::shared_ptr<CheckedSession> checked(SessionInputs inputs) {
  std::shared_ptr<CheckedSession> s;
  {
    py::gil_scoped_release no_gil;
    s = std::make_shared<CheckedSession>(check_session(std::move(inputs)));
  }
  // The CLI prints its warnings on stderr; Python users get them as warnings.
  for (const std::string& w : s->warnings) PyErr_WarnEx(PyExc_UserWarning, w.c_str(), 1);
  return s;
}

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw InputError(InputLocation{path, 0, ""}, "cannot read the file");
  std::ostringstream text;
  text << in.rdbuf();
  return text.str();
}

// `fix`: "lambda=1.2,mu" as on the command line, a list of names, or a dict name -> value or None.
std::string fix_text(const py::object& fix) {
  if (fix.is_none()) return "";
  if (py::isinstance<py::str>(fix)) return fix.cast<std::string>();
  std::string text;
  const auto add = [&text](const std::string& item) { text += (text.empty() ? "" : ",") + item; };
  if (py::isinstance<py::dict>(fix)) {
    for (const auto& [name, value] : fix.cast<py::dict>()) {
      const std::string n = py::str(name);
      add(value.is_none() ? n : n + "=" + py::repr(py::float_(value.cast<double>())).cast<std::string>());
    }
    return text;
  }
  for (const py::handle name : fix) add(py::str(name));
  return text;
}

}  // namespace

void define_session(py::module_& m) {
  py::class_<CheckedSession, std::shared_ptr<CheckedSession>>(m, "Session", R"(A measurement session ready to fit.

Session.from_files(measurements, tle, ...) reads the files as `magrec fit` does; Session.from_arrays(times,
h_device_nT, tle) takes numpy arrays. Both make every check of `magrec fit` (raising magrec.InputError with
its message) and issue its warnings as Python warnings.)")
      .def_static(
          "from_files",
          [](const py::object& measurements, const py::object& tle, const py::object& from, const py::object& to,
             const py::object& config) {
            SessionInputs in;
            in.config = config_with_interval(config, from, to);
            const std::string measurements_path = path_string(measurements), tle_path = path_string(tle);
            {
              py::gil_scoped_release no_gil;
              in.all = read_measurements_csv(measurements_path);
            }
            in.tle_source = tle_path;
            in.read_tle_source = true;
            return checked(std::move(in));
          },
          py::arg("measurements"), py::arg("tle"), py::kw_only(), py::arg("from_") = py::none(),
          py::arg("to") = py::none(), py::arg("config") = py::none(),
          R"(A session from a measurements CSV (time,h1,h2,h3: UTC, nT, device frame) and a TLE file.

from_, to: use the samples in [from_, to] only (ISO-8601 UTC strings, datetime64 or unix seconds);
config: a FIT.toml whose [fit] interval, [environment] and [integrator] settings apply (its fit
options apply in magrec.fit). The element set nearest the middle of the session is used.)")
      .def_static(
          "from_arrays",
          [](const py::object& times, const py::object& h_device_nT, const py::object& tle, const py::object& from,
             const py::object& to, const py::object& config) {
            SessionInputs in;
            in.config = config_with_interval(config, from, to);
            in.all = series_from_arrays(times, h_device_nT);
            std::tie(in.sets, in.tle_source) = element_sets(tle);
            return checked(std::move(in));
          },
          py::arg("times"), py::arg("h_device_nT"), py::arg("tle"), py::kw_only(), py::arg("from_") = py::none(),
          py::arg("to") = py::none(), py::arg("config") = py::none(),
          R"(A session from arrays: times (N: unix seconds t_unix_s, ISO-8601 UTC strings or datetime64; unix
seconds are rounded to the microsecond), h_device_nT (N x 3, nT, device frame) and the element sets
(TLE text, its lines, a magrec.Tle or a list of them). Other arguments as from_files.)")
      .def_property_readonly("time", [](const CheckedSession& s) { return to_datetime64_array(s.selected.time); },
                             "The sample times used (inside from_/to), datetime64[ns] UTC.")
      .def_property_readonly("t_s", [](const CheckedSession& s) { return make_array(s.t_s, {static_cast<py::ssize_t>(s.t_s.size())}, {}); },
                             "Seconds since the first sample.")
      .def_property_readonly("h_device_nT",
                             [](const CheckedSession& s) {
                               const Eigen::Matrix3Xd& h = s.selected.h_device_nT;
                               py::array_t<double> out({static_cast<py::ssize_t>(h.cols()), py::ssize_t{3}});
                               std::copy(h.data(), h.data() + h.size(), out.mutable_data());
                               return out;
                             })
      .def_property_readonly("N", [](const CheckedSession& s) { return s.selected.size(); })
      .def_property_readonly("tle", [](const CheckedSession& s) { return s.tle; }, "The element set used.")
      .def_property_readonly("tle_age_days", [](const CheckedSession& s) { return s.tle_age_days; })
      .def_property_readonly("warnings", [](const CheckedSession& s) { return s.warnings; })
      .def("__repr__", [](const CheckedSession& s) {
        return "<magrec.Session " + std::to_string(s.selected.size()) + " samples from " +
               s.selected.time.front().iso8601(3) + fmt::format(" over {:.1f} min, TLE epoch ", s.t_s.back() / 60.0) +
               s.tle.epoch.iso8601(0) + ">";
      });

  m.def(
      "fit",
      [](const CheckedSession& session, const py::object& fix, const std::optional<std::string>& calibration,
         const std::optional<std::string>& robust, const std::optional<double>& robust_scale_nT,
         const std::optional<std::uint64_t>& seed, const std::optional<int>& search_rounds,
         const std::optional<double>& search_budget_s, const py::object& initial, const std::optional<int>& threads,
         const std::optional<int>& max_iterations, bool keep_outliers, bool bias_drift) {
        FitRequest request;
        request.fix = fix_text(fix);
        request.calibration = calibration;
        request.robust = robust;
        request.robust_scale_nT = robust_scale_nT;
        request.seed = seed;
        request.search_rounds = search_rounds;
        request.search_budget_s = search_budget_s;
        request.threads = threads;
        request.max_iterations = max_iterations;
        request.keep_outliers = keep_outliers;
        request.bias_drift = bias_drift;
        if (py::isinstance<FitOutcome>(initial)) {
          request.initial_text = initial.cast<const FitOutcome&>().report_json;
          request.initial_source = "<Reconstruction>";
        } else if (py::isinstance<py::dict>(initial)) {
          request.initial_text = py::module_::import("json").attr("dumps")(initial).cast<std::string>();
          request.initial_source = "<initial>";
        } else if (!initial.is_none()) {
          request.initial_source = path_string(initial);
        }
        std::shared_ptr<FitOutcome> out;
        {
          py::gil_scoped_release no_gil;
          if (!request.initial_text && !request.initial_source.empty())
            request.initial_text = read_text(request.initial_source);
          out = fit_session(session, request);
        }
        return out;
      },
      py::arg("session"), py::kw_only(), py::arg("fix") = py::none(), py::arg("calibration") = py::none(),
      py::arg("robust") = py::none(), py::arg("robust_scale_nT") = py::none(), py::arg("seed") = py::none(),
      py::arg("search_rounds") = py::none(), py::arg("search_budget_s") = py::none(), py::arg("initial") = py::none(),
      py::arg("threads") = py::none(), py::arg("max_iterations") = py::none(), py::arg("keep_outliers") = false,
      py::arg("bias_drift") = false,
      R"(Reconstructs the motion of a session and estimates its parameters, as `magrec fit` does.

Without `initial` the global search starts from the data alone. Options as on the command line:
fix ("lambda=1.2,mu", a list of names, or a dict name -> value or None for the initial value),
calibration ("auto", "none", "scale", "symmetric", "full"), robust ("none", "huber", "cauchy") with
robust_scale_nT, seed and threads of the search, search_rounds, search_budget_s, initial (a
report.json / truth.json path, a dict of the same form, or a Reconstruction), max_iterations,
keep_outliers, bias_drift. Returns a magrec.Reconstruction; the GIL is released during the fit.
Raises magrec.InputError with the CLI's messages, magrec.NumericalError when the model cannot be
evaluated. A fit that did not converge or is suspect is returned (see .converged, .diagnostics).)");
}

}  // namespace magrec::python
