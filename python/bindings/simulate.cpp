// Python binding of the simulate layer: magrec.simulate(case) makes a synthetic session with known
// truth, as `magrec simulate` does, and returns it as numpy arrays instead of files: the sample
// times (datetime64 [ns] UTC, unix seconds, seconds since t1), the readings h_device_nT (N x 3, nT,
// device frame D), the TLE lines to fit them with, and the truth (parameters in rad and seed units,
// states with ω in rad/s body frame and Q body -> TEME scalar first). The case is a CASE.toml path
// or a dict with the same sections and keys (docs/cli.md). The integration runs without the GIL.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <filesystem>
#include <memory>
#include <sstream>
#include <string>
#include <variant>
#include <vector>

#include <toml++/toml.h>

#include "convert.hpp"
#include "magrec/core/error.hpp"
#include "magrec/estimate/parameters.hpp"
#include "magrec/io/case_toml.hpp"
#include "magrec/orbit/tle.hpp"
#include "magrec/simulate/session_case.hpp"
#include "magrec/simulate/simulate_session.hpp"

namespace magrec::python {

namespace {

// What a dict case is called in messages (a file case is named by its path).
constexpr const char* kDictCaseSource = "case";

// One value of a case dict as TOML.
using CaseValue = std::variant<bool, long long, double, std::string, toml::table, toml::array>;

CaseValue case_value(const py::handle& value, const std::string& key);

toml::table toml_table_from(const py::dict& dict, const std::string& prefix) {
  toml::table out;
  for (const auto& [k, v] : dict) {
    if (!py::isinstance<py::str>(k))
      throw InputError(InputLocation{kDictCaseSource, 0, prefix.empty() ? "<key>" : prefix},
                       "keys must be strings, got " + py::str(py::type::of(k)).cast<std::string>());
    const std::string name = k.cast<std::string>();
    std::visit([&out, &name](auto&& x) { out.insert_or_assign(name, std::move(x)); },
               case_value(v, prefix.empty() ? name : prefix + "." + name));
  }
  return out;
}

// `key` (dotted) names the value in errors. Order matters: bool is an int in Python, numpy
// scalars are neither, and a string is a sequence.
CaseValue case_value(const py::handle& value, const std::string& key) {
  const py::module_ np = py::module_::import("numpy");
  if (py::isinstance<py::bool_>(value) || py::isinstance(value, np.attr("bool_"))) return value.cast<bool>();
  if (py::isinstance<py::int_>(value) || py::isinstance(value, np.attr("integer"))) return value.cast<long long>();
  if (py::isinstance<py::float_>(value) || py::isinstance(value, np.attr("floating"))) return value.cast<double>();
  if (py::isinstance<py::str>(value)) return value.cast<std::string>();
  if (py::isinstance<py::dict>(value)) return toml_table_from(value.cast<py::dict>(), key);
  if (py::isinstance<py::list>(value) || py::isinstance<py::tuple>(value) || py::isinstance<py::array>(value)) {
    const py::object items =
        py::isinstance<py::array>(value) ? value.attr("tolist")() : py::reinterpret_borrow<py::object>(value);
    toml::array array;
    for (const py::handle item : items)
      std::visit([&array](auto&& x) { array.push_back(std::move(x)); }, case_value(item, key));
    return array;
  }
  throw InputError(InputLocation{kDictCaseSource, 0, key},
                   "expected a number, string, list or dict, got " + py::str(py::type::of(value)).cast<std::string>());
}

// The case of a dict: the same reader as a CASE.toml (every check, every message), with the line
// numbers of the generated text dropped (they point into no file the user has).
SessionCase case_from_dict(const py::dict& dict, const std::string& base_dir) {
  std::ostringstream text;
  text << toml_table_from(dict, "");
  try {
    return parse_session_case(text.str(), kDictCaseSource, base_dir);
  } catch (const InputError& e) {
    if (e.where().file != kDictCaseSource) throw;  // e.g. the TLE file named by satellite.tle_file
    throw InputError(InputLocation{kDictCaseSource, 0, e.where().field}, e.description());
  }
}

py::array_t<double> rows_of(const Eigen::Matrix3Xd& m) {
  // Column-major 3 x N is row-major N x 3.
  py::array_t<double> out({static_cast<py::ssize_t>(m.cols()), py::ssize_t{3}});
  std::copy(m.data(), m.data() + m.size(), out.mutable_data());
  return out;
}

py::array_t<double> vector_of(const Eigen::VectorXd& v) {
  py::array_t<double> out(static_cast<py::ssize_t>(v.size()));
  std::copy(v.data(), v.data() + v.size(), out.mutable_data());
  return out;
}

py::dict simulation_dict(const SessionCase& c, const Tle& tle, const SimulatedSession& s) {
  const auto n = static_cast<py::ssize_t>(s.t_s.size());
  std::vector<UtcInstant> time = s.time;
  py::dict out;
  out["time"] = to_datetime64_array(time);
  out["t_unix_s"] = to_unix_seconds_array(time);
  out["t_s"] = make_array(s.t_s, {n}, {});
  out["h_device_nT"] = rows_of(s.h_device_nT);
  out["h_model_device_nT"] = rows_of(s.h_model_device_nT);
  py::array_t<bool> outlier(n);
  std::copy(s.outlier.begin(), s.outlier.end(), outlier.mutable_data());
  out["outlier"] = outlier;
  py::list lines;
  if (!tle.name.empty()) lines.append(tle.name);
  lines.append(tle.line1);
  lines.append(tle.line2.substr(0, 69));
  out["tle_lines"] = lines;

  py::dict truth;
  const ModelParameters& t = c.truth;
  truth["lambda"] = t.lambda;
  truth["mu"] = t.mu;
  truth["gamma"] = t.gamma_rad;
  truth["alpha"] = t.alpha_rad;
  truth["beta"] = t.beta_rad;
  truth["p1"] = t.p_seed[0];
  truth["p2"] = t.p_seed[1];
  truth["p3"] = t.p_seed[2];
  if (t.torque_axis != 0) {
    truth["epsilon"] = t.epsilon_rad_s2;
    truth["epsilon_rate"] = t.epsilon_rate_rad_s3;
    truth["torque_axis"] = t.torque_axis;
  }
  truth["omega_rad_s"] = vector_of(c.initial.omega_body_rad_s);
  truth["quaternion"] = vector_of(c.initial.q_body_to_teme);
  truth["sigma_nT"] = c.sigma_nT;
  truth["bias_nT"] = vector_of(c.bias_nT);
  truth["bias_drift_nT_s"] = vector_of(c.bias_drift_nT_s);
  Eigen::Matrix<double, 3, 3, Eigen::RowMajor> s_rows = c.calibration;
  py::array_t<double> calibration({py::ssize_t{3}, py::ssize_t{3}});
  std::copy(s_rows.data(), s_rows.data() + 9, calibration.mutable_data());
  truth["calibration"] = calibration;
  truth["outlier_fraction"] = c.outlier_fraction;
  Eigen::Matrix3Xd omega(3, n);
  Eigen::Matrix4Xd q(4, n);
  for (py::ssize_t k = 0; k < n; ++k) {
    omega.col(k) = s.states[static_cast<std::size_t>(k)].omega_body_rad_s;
    q.col(k) = s.states[static_cast<std::size_t>(k)].q_body_to_teme;
  }
  truth["omega_body_rad_s"] = rows_of(omega);
  py::array_t<double> q_rows({n, py::ssize_t{4}});
  std::copy(q.data(), q.data() + q.size(), q_rows.mutable_data());
  truth["q_body_to_teme"] = q_rows;
  out["truth"] = truth;
  out["seed"] = c.seed;
  return out;
}

}  // namespace

void define_simulate(py::module_& m) {
  m.def(
      "simulate",
      [](const py::object& case_spec, const py::object& base_dir) {
        SessionCase c;
        if (py::isinstance<py::dict>(case_spec)) {
          const std::string dir =
              base_dir.is_none() ? std::filesystem::current_path().string() : py::str(base_dir).cast<std::string>();
          c = case_from_dict(case_spec.cast<py::dict>(), dir);
        } else {
          const py::object path = py::module_::import("os").attr("fspath")(case_spec);
          if (!py::isinstance<py::str>(path))
            throw InputError(InputLocation{"", 0, "case"}, "expected a CASE.toml path or a dict");
          c = read_session_case(path.cast<std::string>());
        }
        SimulatedCase simulated;
        {
          py::gil_scoped_release no_gil;
          simulated = simulate_case(c);
        }
        return simulation_dict(c, simulated.tle, simulated.session);
      },
      py::arg("case"), py::kw_only(), py::arg("base_dir") = py::none(),
      R"(A synthetic session with known truth, as `magrec simulate` makes it (the same case gives the same numbers).

case: a CASE.toml path, or a dict of its sections ({"satellite": {"tle": "..."}, "session": {...},
"truth": {...}, "noise": {...}}, keys and units in docs/cli.md); base_dir: where a dict's
satellite.tle_file is looked up (default: the current directory).
Returns a dict: time (datetime64[ns] UTC), t_unix_s, t_s (s since t1), h_device_nT (N x 3, nT,
device frame, the noisy readings), h_model_device_nT (N x 3, noise-free A h, no bias), outlier (N,
bool), tle_lines (the element set to fit with), seed, and truth: lambda, mu, gamma, alpha, beta
(rad), p1..p3 (seed units), omega_rad_s (3, body), quaternion (4, body -> TEME, scalar first),
sigma_nT, bias_nT, bias_drift_nT_s, calibration (3 x 3), and the true states at every sample
omega_body_rad_s (N x 3) and q_body_to_teme (N x 4).
Raises magrec.InputError with the messages of `magrec simulate` ("case: truth.mu: ..." for a dict).)");
}

}  // namespace magrec::python
