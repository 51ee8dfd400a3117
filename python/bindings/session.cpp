// Python bindings of a measurement session and of the fit: magrec.Session.from_files /
// from_arrays (the library's Session, pipeline/session.hpp: every check `magrec fit` makes, with
// its messages) and magrec.fit(session, ...) with the options of `magrec fit`
// (pipeline/session_fit.hpp), returning a magrec.Reconstruction (result.cpp). Only the Python
// arguments are converted here; reading, the checks, the search and the fit run without the GIL.
// Units: h in nT (device frame D), times UTC.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <cmath>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "convert.hpp"
#include "magrec/core/angle_units.hpp"
#include "magrec/core/error.hpp"
#include "magrec/io/fit_config.hpp"
#include "magrec/io/measurements_csv.hpp"
#include "magrec/orbit/tle.hpp"
#include "magrec/pipeline/session.hpp"
#include "magrec/pipeline/session_fit.hpp"
#include "magrec/time/utc_instant.hpp"
#include "result.hpp"

namespace magrec::python {

namespace {

// What a session built from arrays, and its element sets given as text, are called in messages.
constexpr const char* kArraysSource = "<arrays>";
constexpr const char* kTleTextSource = "<tle>";

std::string path_string(const py::handle& path) { return py::str(py::module_::import("os").attr("fspath")(path)); }

// from_ / to: a string is read as the CLI reads --from / --to (same messages); datetime64 and unix
// seconds as everywhere else.
std::optional<UtcInstant> optional_instant(const py::object& value, const char* option) {
  if (value.is_none()) return std::nullopt;
  if (py::isinstance<py::str>(value)) return parse_utc_option(value.cast<std::string>(), option);
  const Instants t = to_instants_any(value, option);
  if (!t.shape.empty() || t.values.size() != 1)
    throw InputError(InputLocation{"", 0, option},
                     "expected one time (an ISO-8601 UTC string, datetime64 or unix seconds)");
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
  throw InputError(InputLocation{"", 0, "tle"},
                   "expected TLE text, a list of its lines, a magrec.Tle or a list of them");
}

// Rows of (N, 3) readings and their times, checked as the CSV reader checks a file's rows.
MeasurementSeries series_from_arrays(const py::object& times, const py::object& h_device_nT) {
  const py::array h = py::module_::import("numpy").attr("asarray")(h_device_nT, "float64");
  if (h.ndim() != 2 || h.shape(1) != 3) {
    std::string shape = "(";
    for (py::ssize_t i = 0; i < h.ndim(); ++i) shape += (i ? ", " : "") + std::to_string(h.shape(i));
    throw InputError(InputLocation{"", 0, "h_device_nT"},
                     "expected an array of shape (N, 3), got " + shape + (h.ndim() == 1 ? ",)" : ")"));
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
                       m.time[k].iso8601(6) + " does not follow times[" + std::to_string(k - 1) +
                           "] = " + m.time[k - 1].iso8601(6) + ": times must increase");
  }
  return m;
}

// A Session with the options it was made with: fit() starts from the same FIT.toml.
struct PythonSession {
  std::shared_ptr<const Session> session;
  FitConfig config;
  std::string config_path;  // "" without a FIT.toml
};

FitConfig session_config(const py::object& config, const py::object& from, const py::object& to) {
  FitConfig c = config.is_none() ? FitConfig{} : read_fit_config(path_string(config));
  if (auto f = optional_instant(from, "--from")) c.from = f;
  if (auto t = optional_instant(to, "--to")) c.to = t;
  return c;
}

PythonSession made(Session session, FitConfig config, const py::object& config_path) {
  PythonSession out;
  out.session = std::make_shared<const Session>(std::move(session));
  out.config = std::move(config);
  out.config_path = config_path.is_none() ? "" : path_string(config_path);
  // The CLI prints its warnings on stderr; Python users get them as warnings.
  // Under `-W error` a warning is an exception: raise it.
  for (const std::string& w : out.session->warnings())
    if (PyErr_WarnEx(PyExc_UserWarning, w.c_str(), 1) != 0) throw py::error_already_set();
  return out;
}

// Thrown through the search when Python has a pending signal (Ctrl-C).
struct SearchInterrupted {};

// `prior`: "lambda=5.6:0.3" as on the command line, a list of such strings, or a dict name ->
// (value, sigma), "inertia" -> ([I1, I2, I3], sigma or [s1, s2, s3]).
std::vector<std::string> prior_texts(const py::object& prior) {
  if (py::isinstance<py::str>(prior)) return {prior.cast<std::string>()};
  std::vector<std::string> out;
  const auto numbers = [](const py::handle& v) {
    if (py::isinstance<py::float_>(v) || py::isinstance<py::int_>(v)) return fmt::format("{:.17g}", v.cast<double>());
    std::string text;
    for (const double x : v.cast<std::vector<double>>()) text += fmt::format("{}{:.17g}", text.empty() ? "" : ",", x);
    return text;
  };
  if (py::isinstance<py::dict>(prior)) {
    for (const auto& [name, value] : prior.cast<py::dict>()) {
      const auto pair = value.cast<py::tuple>();
      if (pair.size() != 2)
        throw InputError(InputLocation{"", 0, "prior"}, "a dict prior maps a name to (value, sigma)");
      out.push_back(py::str(name).cast<std::string>() + "=" + numbers(pair[0]) + ":" + numbers(pair[1]));
    }
    return out;
  }
  for (const py::handle item : prior) out.push_back(py::str(item).cast<std::string>());
  return out;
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
  py::class_<PythonSession>(m, "Session", R"(A measurement session ready to fit.

Session.from_files(measurements, tle, ...) reads the files as `magrec fit` does; Session.from_arrays(times,
h_device_nT, tle) takes numpy arrays. Both make every check of `magrec fit` (raising magrec.InputError with
its message) and issue its warnings as Python warnings.)")
      .def_static(
          "from_files",
          [](const py::object& measurements, const py::object& tle, const py::object& from, const py::object& to,
             const py::object& config, const py::object& columns, const std::optional<std::string>& units,
             const std::optional<std::string>& time_format, bool skip_bad_rows, const std::optional<long>& norad,
             const std::optional<std::string>& name, const py::object& gyro, const py::object& gyro_columns,
             const std::optional<std::string>& gyro_units, const std::optional<std::string>& gyro_time_format) {
            FitConfig c = session_config(config, from, to);
            MeasurementsReadOptions& read = c.input;
            if (!columns.is_none()) {
              read.columns = py::isinstance<py::dict>(columns)
                                 ? columns.cast<std::map<std::string, std::string>>()
                                 : parse_column_map(columns.cast<std::string>(), "--columns");
              read.columns_source = "--columns";
            }
            if (units) {
              read.unit = *units;
              read.unit_source = "--units";
            }
            if (time_format) read.time_format = parse_time_format(*time_format, "--time-format");
            if (skip_bad_rows) read.skip_bad_rows = true;
            if (norad) c.orbit.norad = norad;
            if (name) c.orbit.name = *name;
            // The gyro check, as --gyro, --gyro-columns, --gyro-units, --gyro-time-format.
            if (!gyro.is_none()) c.gyro_file = path_string(gyro);
            if (!gyro_columns.is_none()) {
              std::string text;
              if (py::isinstance<py::dict>(gyro_columns)) {
                for (const auto& [role, column] : gyro_columns.cast<std::map<std::string, std::string>>())
                  text += role + "=" + column + ",";
              } else {
                text = gyro_columns.cast<std::string>();
              }
              c.gyro.columns = parse_gyro_column_map(text, "--gyro-columns");
              c.gyro.columns_source = "--gyro-columns";
            }
            if (gyro_units) {
              c.gyro.unit = *gyro_units;
              c.gyro.unit_source = "--gyro-units";
            }
            if (gyro_time_format) c.gyro.time_format = parse_time_format(*gyro_time_format, "--gyro-time-format");
            if (skip_bad_rows) c.gyro.skip_bad_rows = true;
            const std::string measurements_path = path_string(measurements), tle_path = path_string(tle);
            std::optional<Session> session;
            {
              py::gil_scoped_release no_gil;
              session.emplace(Session::from_files(measurements_path, tle_path, c));
            }
            return made(std::move(*session), std::move(c), config);
          },
          py::arg("measurements"), py::arg("tle"), py::kw_only(), py::arg("from_") = py::none(),
          py::arg("to") = py::none(), py::arg("config") = py::none(), py::arg("columns") = py::none(),
          py::arg("units") = py::none(), py::arg("time_format") = py::none(), py::arg("skip_bad_rows") = false,
          py::arg("norad") = py::none(), py::arg("name") = py::none(), py::arg("gyro") = py::none(),
          py::arg("gyro_columns") = py::none(), py::arg("gyro_units") = py::none(),
          py::arg("gyro_time_format") = py::none(),
          R"(A session from a measurements CSV and a TLE file, read and checked as `magrec fit` does.

from_, to: use the samples in [from_, to] only (ISO-8601 UTC strings, datetime64 or unix seconds);
config: a FIT.toml (its fit options apply in magrec.fit); columns ("time=utc,h1=mag_x,..." or a
dict), units ("nT", "uT", "mG", "G", "T"), time_format ("iso", "unix") and skip_bad_rows: the
measurements dialect, as --columns, --units, --time-format, --skip-bad-rows; norad, name: which
object of a multi-object TLE file. The element set nearest the middle of the session is used.
gyro, gyro_columns ("time=utc,w1=acc_x,..." or a dict), gyro_units ("deg/s", "rad/s"; required unless
the header gives it), gyro_time_format: an onboard gyro to check the fitted motion against, as
--gyro, --gyro-columns, --gyro-units, --gyro-time-format; the fit's report_json then has
"gyro_check" (docs/cli.md).)")
      .def_static(
          "from_arrays",
          [](const py::object& times, const py::object& h_device_nT, const py::object& tle, const py::object& from,
             const py::object& to, const py::object& config) {
            FitConfig c = session_config(config, from, to);
            MeasurementSeries all = series_from_arrays(times, h_device_nT);
            auto [sets, tle_source] = element_sets(tle);
            std::optional<Session> session;
            {
              py::gil_scoped_release no_gil;
              session.emplace(Session::from_series(std::move(all), sets, c, tle_source));
            }
            return made(std::move(*session), std::move(c), config);
          },
          py::arg("times"), py::arg("h_device_nT"), py::arg("tle"), py::kw_only(), py::arg("from_") = py::none(),
          py::arg("to") = py::none(), py::arg("config") = py::none(),
          R"(A session from arrays: times (N: unix seconds t_unix_s, ISO-8601 UTC strings or datetime64; unix
seconds are rounded to the microsecond), h_device_nT (N x 3, nT, device frame) and the element sets
(TLE text, its lines, a magrec.Tle or a list of them). from_, to and config as from_files.)")
      .def_property_readonly(
          "time", [](const PythonSession& s) { return to_datetime64_array(s.session->measurements().time); },
          "The sample times used (inside from_/to), datetime64[ns] UTC.")
      .def_property_readonly(
          "t_s",
          [](const PythonSession& s) {
            const std::vector<double>& t = s.session->t_s();
            return make_array(t, {static_cast<py::ssize_t>(t.size())}, {});
          },
          "Seconds since the first sample.")
      .def_property_readonly("h_device_nT",
                             [](const PythonSession& s) {
                               const Eigen::Matrix3Xd& h = s.session->measurements().h_device_nT;
                               py::array_t<double> out({static_cast<py::ssize_t>(h.cols()), py::ssize_t{3}});
                               std::copy(h.data(), h.data() + h.size(), out.mutable_data());
                               return out;
                             })
      .def_property_readonly("N", [](const PythonSession& s) { return s.session->measurements().size(); })
      .def_property_readonly(
          "tle", [](const PythonSession& s) { return s.session->tle(); }, "The element set used.")
      .def_property_readonly("tle_age_days", [](const PythonSession& s) { return s.session->tle_age_days(); })
      .def_property_readonly("warnings", [](const PythonSession& s) { return s.session->warnings(); })
      .def("__repr__", [](const PythonSession& p) {
        const Session& s = *p.session;
        return "<magrec.Session " + std::to_string(s.measurements().size()) + " samples from " + s.t1().iso8601(3) +
               fmt::format(" over {:.1f} min, TLE epoch ", s.t_s().back() / 60.0) + s.tle().epoch.iso8601(0) + ">";
      });

  m.def(
      "fit",
      [](const PythonSession& session, const py::object& fix, const std::optional<std::string>& calibration,
         const std::optional<std::string>& robust, const std::optional<double>& robust_scale_nT,
         const std::optional<std::uint64_t>& seed, const std::optional<int>& search_rounds,
         const std::optional<double>& search_budget_s, const py::object& initial, const std::optional<int>& threads,
         const std::optional<int>& max_iterations, bool keep_outliers, bool bias_drift,
         const std::optional<int>& torque_axis, const py::object& inertia_kg_m2, const py::object& prior,
         bool estimate_time_offset, bool use_gyro, const std::optional<double>& gyro_sigma_deg_s, bool torque_rate) {
        // As `magrec fit` merges its command line into FIT.toml's options.
        SessionFitOptions o;
        o.config = session.config;
        FitOptions& options = o.config.options;
        if (max_iterations) options.max_iterations = *max_iterations;
        if (threads) o.config.threads = *threads;
        if (seed) o.config.seed = *seed;
        const std::string fix_list = fix_text(fix);
        if (!fix_list.empty()) {  // replaces the file's list
          FixedParameters given = FixedParameters::parse(fix_list, "--fix");
          options.fixed.by_name.swap(given.by_name);
        }
        o.fix_source = fix_list.empty() ? session.config_path + " [fit.fix]" : "--fix";
        o.config_path = session.config_path;
        if (robust) options.robust_loss = parse_robust_loss(*robust, InputLocation{"", 0, "--robust"});
        if (robust_scale_nT) options.robust_scale_nT = *robust_scale_nT;
        if (calibration)
          o.config.calibration = parse_calibration_choice(*calibration, InputLocation{"", 0, "--calibration"});
        if (bias_drift) options.bias_drift = true;
        if (torque_axis) {
          if (*torque_axis < 1 || *torque_axis > 3)
            throw InputError(InputLocation{"", 0, "torque_axis"}, "must be 1, 2 or 3");
          options.torque_axis = *torque_axis;
        }
        if (torque_rate) options.torque_rate = true;
        if (!inertia_kg_m2.is_none()) {
          // Named as on the command line, so that a refusal reads as the CLI's.
          if (py::isinstance<py::str>(inertia_kg_m2))
            o.config.inertia = parse_inertia_kg_m2(inertia_kg_m2.cast<std::string>(), "--inertia-kg-m2");
          else if (py::isinstance<py::float_>(inertia_kg_m2) || py::isinstance<py::int_>(inertia_kg_m2))
            o.config.inertia = inertia_from_values({inertia_kg_m2.cast<double>()}, "--inertia-kg-m2");
          else o.config.inertia = inertia_from_values(inertia_kg_m2.cast<std::vector<double>>(), "--inertia-kg-m2");
        }
        if (!prior.is_none()) {  // replaces the file's priors, as --prior does
          options.priors.clear();
          for (const std::string& text : prior_texts(prior)) {
            std::vector<ParameterPrior> more = parse_priors(text, "--prior", options.priors);
            options.priors.insert(options.priors.end(), more.begin(), more.end());
          }
        }
        if (estimate_time_offset) o.config.estimate_time_offset = true;
        if (use_gyro) o.config.use_gyro = true;
        if (gyro_sigma_deg_s) o.config.gyro_sigma_rad_s = *gyro_sigma_deg_s * kRadPerDeg;  // checked by fit_session
        o.search_budget_s = search_budget_s;
        if (search_rounds) o.max_search_rounds = *search_rounds;
        o.screen_outliers = !keep_outliers;
        if (py::isinstance<FitOutcome>(initial)) {
          o.initial_path = "<Reconstruction>";
          o.initial_text = initial.cast<const FitOutcome&>().report_json;
        } else if (py::isinstance<py::dict>(initial)) {
          o.initial_path = "<initial>";
          o.initial_text = py::module_::import("json").attr("dumps")(initial).cast<std::string>();
        } else if (!initial.is_none()) {
          o.initial_path = path_string(initial);
        }
        // Ctrl-C stops a global search at its next stage (the search calls `progress` between its
        // parallel stages, from the calling thread): the KeyboardInterrupt is raised here.
        o.progress = [](const std::string&, double) {
          const py::gil_scoped_acquire gil;
          if (PyErr_CheckSignals() != 0) throw SearchInterrupted{};
        };
        auto out = std::make_shared<FitOutcome>();
        out->session = session.session;
        out->options = std::move(o);
        try {
          py::gil_scoped_release no_gil;
          out->fit = fit_session(*out->session, out->options);
          out->report_json = session_report_json(*out->session, out->fit, out->options).dump(1) + "\n";
          out->motion = session_motion(*out->session, out->fit);
        } catch (const SearchInterrupted&) {
          throw py::error_already_set();  // the signal's exception, set by PyErr_CheckSignals
        }
        out->options.progress = nullptr;  // holds no Python state, but the result needs no callback
        return out;
      },
      py::arg("session"), py::kw_only(), py::arg("fix") = py::none(), py::arg("calibration") = py::none(),
      py::arg("robust") = py::none(), py::arg("robust_scale_nT") = py::none(), py::arg("seed") = py::none(),
      py::arg("search_rounds") = py::none(), py::arg("search_budget_s") = py::none(), py::arg("initial") = py::none(),
      py::arg("threads") = py::none(), py::arg("max_iterations") = py::none(), py::arg("keep_outliers") = false,
      py::arg("bias_drift") = false, py::arg("torque_axis") = py::none(), py::arg("inertia_kg_m2") = py::none(),
      py::arg("prior") = py::none(), py::arg("estimate_time_offset") = false, py::arg("use_gyro") = false,
      py::arg("gyro_sigma_deg_s") = py::none(), py::arg("torque_rate") = false,
      R"(Reconstructs the motion of a session and estimates its parameters, as `magrec fit` does.

Without `initial` the global search starts from the data alone. Options as on the command line:
fix ("lambda=1.2,mu", a list of names, or a dict name -> value or None for the initial value),
calibration ("auto", "none", "scale", "symmetric", "full"), robust ("none", "huber", "cauchy") with
robust_scale_nT, seed and threads of the search, search_rounds, search_budget_s, initial (a
report.json / truth.json path, a dict of the same form, or a Reconstruction), max_iterations,
keep_outliers, bias_drift, torque_axis (1, 2 or 3: also estimate a constant body torque about
that axis, "epsilon" = torque / I_k in rad/s^2) with torque_rate (let it change linearly in time:
"epsilon_rate" in rad/s^3, t since t1), inertia_kg_m2 (I1, or [I1, I2, I3] or "I1,I2,I3", which also fixes
lambda and mu: .physical then gives inertia, dipole and torque in SI, and fix may name m1..m3 in
A m^2), prior (Gaussian priors: "lambda=5.6:0.3,mu=0.82:0.05", a list of such strings, or a dict
name -> (value, sigma), with "inertia" -> ([I1, I2, I3], sigma or [s1, s2, s3]) in kg m^2; .priors
then gives the posterior beside the data's own sigma), estimate_time_offset (also estimate the
magnetometer's time-tag offset; report_json()'s "time_offset"), use_gyro (fit the session's gyro
rates too, with their own bias and noise, as --use-gyro; gyro_sigma_deg_s gives that noise instead of
estimating it; report_json()'s "gyro_fusion"). Returns a magrec.Reconstruction; the GIL is released during the fit, and
Ctrl-C stops a global search at its next stage (KeyboardInterrupt).
Raises magrec.InputError with the CLI's messages, magrec.NumericalError when the model cannot be
evaluated. A fit that did not converge or is suspect is returned (see .converged, .diagnostics).)");
}

}  // namespace magrec::python
