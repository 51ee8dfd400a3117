// Python class magrec.Reconstruction: the result of magrec.fit() — parameters with σ and unit, the
// covariance in `parameter_order`, the diagnostics and verdict, the motion at the samples as a dict
// of 1-D numpy arrays (pandas.DataFrame(result.motion) works), the motion at any other times from
// the integrator's dense output (attitude_at), the report.json text the CLI writes, and the files
// and figures of `magrec fit --out DIR`. Angles in rad, ω in rad/s (body frame B), quaternions
// B -> TEME / GCRF / LVLH scalar first, fields in nT (device frame D), times UTC.
#include "result.hpp"

#include <pybind11/numpy.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <numeric>
#include <optional>

#include <nlohmann/json.hpp>

#include "convert.hpp"
#include "magrec/core/error.hpp"
#include "magrec/estimate/parameters.hpp"
#include "magrec/io/aem.hpp"
#include "magrec/io/output_paths.hpp"
#include "magrec/io/plot_runner.hpp"

namespace magrec::python {

namespace {

// One entry of Reconstruction.parameters; unpacks as (value, sigma, unit).
struct ParameterEstimate {
  double value = 0.0;
  std::optional<double> sigma;  // None when fixed; NaN when free but not determined by the data
  std::string unit;
  bool fixed = false;
};

py::object json_to_python(const nlohmann::json& j) { return py::module_::import("json").attr("loads")(j.dump()); }

// The motion records as columns (1-D arrays of the same length): the layout of motion.csv with
// SI angles and the unit in each name. `measurement_columns` adds the model field and residuals.
py::dict motion_columns(const std::vector<MotionRecord>& records, const UtcInstant& t1, bool measurement_columns) {
  const auto n = static_cast<py::ssize_t>(records.size());
  std::vector<UtcInstant> time;
  std::vector<double> t_s;
  time.reserve(records.size());
  for (const MotionRecord& r : records) {
    time.push_back(r.time);
    t_s.push_back(r.time.seconds_since(t1));
  }
  py::dict out;
  out["time"] = to_datetime64_array(time);
  out["t_s"] = make_array(t_s, {n}, {});
  const auto column = [&](const char* name, auto&& get) {
    py::array_t<double> a(n);
    double* p = a.mutable_data();
    for (std::size_t k = 0; k < records.size(); ++k) p[k] = get(records[k]);
    out[name] = a;
  };
  const char* q_names[] = {"q0", "q1", "q2", "q3"};
  for (int i = 0; i < 4; ++i) column(q_names[i], [i](const MotionRecord& r) { return r.q_body_to_teme[i]; });
  const char* w_names[] = {"omega1_rad_s", "omega2_rad_s", "omega3_rad_s"};
  for (int i = 0; i < 3; ++i) column(w_names[i], [i](const MotionRecord& r) { return r.omega_body_rad_s[i]; });
  const char* e_names[] = {"psi_rad", "theta_rad", "phi_rad"};
  for (int i = 0; i < 3; ++i) column(e_names[i], [i](const MotionRecord& r) { return r.euler313_rad[i]; });
  column("delta_rad", [](const MotionRecord& r) { return r.delta_rad; });
  if (measurement_columns) {
    const char* h_names[] = {"h1_model_nT", "h2_model_nT", "h3_model_nT"};
    for (int i = 0; i < 3; ++i) column(h_names[i], [i](const MotionRecord& r) { return r.h_model_device_nT[i]; });
    const char* r_names[] = {"res1_nT", "res2_nT", "res3_nT"};
    for (int i = 0; i < 3; ++i) column(r_names[i], [i](const MotionRecord& r) { return r.residual_nT[i]; });
  }
  const char* g_names[] = {"q_gcrf0", "q_gcrf1", "q_gcrf2", "q_gcrf3"};
  for (int i = 0; i < 4; ++i) column(g_names[i], [i](const MotionRecord& r) { return r.q_body_to_gcrf[i]; });
  const char* l_names[] = {"q_lvlh0", "q_lvlh1", "q_lvlh2", "q_lvlh3"};
  for (int i = 0; i < 4; ++i) column(l_names[i], [i](const MotionRecord& r) { return r.q_body_to_lvlh[i]; });
  return out;
}

py::array_t<double> matrix_array(const Eigen::MatrixXd& m) {
  py::array_t<double> out({static_cast<py::ssize_t>(m.rows()), static_cast<py::ssize_t>(m.cols())});
  auto view = out.mutable_unchecked<2>();
  for (Eigen::Index i = 0; i < m.rows(); ++i)
    for (Eigen::Index j = 0; j < m.cols(); ++j) view(i, j) = m(i, j);
  return out;
}

// The motion at arbitrary times (any order, repeats allowed), inside [t1, tN] of the fit.
py::dict attitude_at(const FitOutcome& o, const py::object& times) {
  const Instants t = to_instants_any(times, "times");
  const UtcInstant t1 = o.session->t1();
  const FitResult& fit = o.fit.reconstruction.fit;
  std::vector<double> t_s(t.values.size());
  for (std::size_t k = 0; k < t.values.size(); ++k) {
    if (t.values[k] < fit.t1 || fit.tN < t.values[k])
      throw InputError(InputLocation{"", 0, t.shape.empty() ? "times" : "times[" + std::to_string(k) + "]"},
                       t.values[k].iso8601(6) + " is outside the fitted session (" + fit.t1.iso8601(3) + " to " +
                           fit.tN.iso8601(3) + "): the motion is only reconstructed there");
    t_s[k] = t.values[k].seconds_since(t1);
  }
  // The integrator wants increasing times: integrate at the distinct sorted ones, then scatter.
  std::vector<std::size_t> order(t_s.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) { return t.values[a] < t.values[b]; });
  std::vector<double> distinct_s;
  std::vector<std::size_t> slot(t_s.size());
  for (std::size_t k = 0; k < order.size(); ++k) {
    if (k == 0 || t.values[order[k - 1]] < t.values[order[k]]) distinct_s.push_back(t_s[order[k]]);
    slot[order[k]] = distinct_s.size() - 1;
  }
  std::vector<MotionRecord> distinct;
  {
    py::gil_scoped_release no_gil;
    distinct = reconstruct_motion_at(o.session->environment(), fit, distinct_s, o.options.config.integrator,
                                     InputLocation{"", 0, "times"});
  }
  std::vector<MotionRecord> records(t_s.size());
  for (std::size_t k = 0; k < t_s.size(); ++k) records[k] = distinct[slot[k]];
  return motion_columns(records, t1, false);
}

std::string out_file(const std::string& dir, const char* name) { return (std::filesystem::path(dir) / name).string(); }

// report.json and motion.csv (and motion-grid.csv for a step) into `dir`, and an AEM of the motion
// (on the grid when there is one), as `magrec fit --out dir [--step s] [--aem file --frame f]`.
void write_outputs(const FitOutcome& o, const std::string& dir, const std::optional<double>& step_s,
                   const std::string& aem_path, const std::string& frame_name) {
  SessionOutputOptions output;
  output.directory = dir;
  output.step_s = step_s;
  output.aem_path = aem_path;
  // The frame's name is checked before anything is written.
  if (!aem_path.empty()) output.aem_frame = aem_reference_frame_from_name(frame_name);
  // Named as the CLI's options, so that the messages are the CLI's.
  prepare_output_directory(dir, "--out");
  if (!aem_path.empty()) check_output_file(aem_path, "--aem");
  write_session_outputs(*o.session, o.fit, o.options, output);
}

}  // namespace

void define_result(py::module_& m) {
  py::class_<ParameterEstimate>(m, "Parameter",
                                "A fitted parameter: value, sigma (None when fixed, NaN when undetermined), unit.")
      .def_readonly("value", &ParameterEstimate::value)
      .def_readonly("sigma", &ParameterEstimate::sigma)
      .def_readonly("unit", &ParameterEstimate::unit)
      .def_readonly("fixed", &ParameterEstimate::fixed)
      .def("__iter__",
           [](const ParameterEstimate& p) {
             return py::iter(py::make_tuple(p.value, p.sigma ? py::cast(*p.sigma) : py::none(), p.unit));
           })
      .def("__repr__", [](const ParameterEstimate& p) {
        const std::string sigma = p.fixed                   ? "fixed"
                                  : std::isfinite(*p.sigma) ? py::repr(py::float_(*p.sigma)).cast<std::string>()
                                                            : "undetermined";
        return "<magrec.Parameter " + py::repr(py::float_(p.value)).cast<std::string>() + " +- " + sigma + " [" +
               p.unit + "]>";
      });

  py::class_<FitOutcome, std::shared_ptr<FitOutcome>>(m, "Reconstruction", R"(The result of magrec.fit().

parameters: dict lambda, mu, gamma, alpha, beta, p1..p3 -> Parameter(value, sigma, unit), as report.json;
initial_state: t1, omega_rad_s (B), quaternion (B -> TEME, scalar first), omega_sigma_rad_s;
covariance / correlation: numpy matrices whose rows follow parameter_order;
diagnostics: the report's "diagnostics" block plus sigma_fit_nT and sigma_noise_nT;
motion: the motion at the samples used, a dict of 1-D numpy arrays (pandas.DataFrame(r.motion));
attitude_at(times): the same columns at any times in [t1, tN] (no model field or residuals);
report_json(): the report.json text `magrec fit` writes; write(dir) / plot(dir): its files and figures.)")
      .def_property_readonly("parameters",
                             [](const FitOutcome& o) {
                               const FitResult& r = o.fit.reconstruction.fit;
                               py::dict out;
                               for (int index : report_parameter_indices()) {
                                 const auto k = static_cast<std::size_t>(index);
                                 ParameterEstimate p;
                                 p.value = r.value[k];
                                 p.fixed = !r.free[k];
                                 if (r.free[k]) p.sigma = r.sigma[k];
                                 p.unit = fit_parameter_units()[k];
                                 out[py::str(fit_parameter_names()[k])] = p;
                               }
                               return out;
                             })
      .def_property_readonly(
          "physical",
          [](const FitOutcome& o) -> py::object {
            if (!o.options.config.inertia) return py::none();
            py::dict out;
            for (const PhysicalQuantity& q : physical_quantities(o.fit.reconstruction.fit, *o.options.config.inertia)) {
              ParameterEstimate p;
              p.value = q.value;
              p.fixed = q.given;
              if (!q.given) p.sigma = q.sigma;
              p.unit = q.unit;
              out[py::str(q.name)] = p;
            }
            return out;
          },
          "With inertia_kg_m2: I1, I2, I3 [kg m^2], m1..m3 [A m^2] (and torque [N m] with a torque axis) -> "
          "Parameter; given inputs are marked fixed. None without inertia_kg_m2.")
      .def_property_readonly(
          "initial_state",
          [](const FitOutcome& o) { return json_to_python(nlohmann::json::parse(o.report_json)["initial_state"]); })
      .def_property_readonly(
          "calibration",
          [](const FitOutcome& o) { return json_to_python(nlohmann::json::parse(o.report_json)["calibration"]); },
          "The report's calibration block: S, bias and drift with their sigmas.")
      .def_property_readonly(
          "priors", [](const FitOutcome& o) { return json_to_python(nlohmann::json::parse(o.report_json)["priors"]); },
          "The report's priors block: per parameter the prior, the posterior and the data's own sigma, and the "
          "agreement test (None without priors).")
      .def_property_readonly("parameter_order",
                             [](const FitOutcome& o) { return o.fit.reconstruction.fit.parameter_order; })
      .def_property_readonly("covariance",
                             [](const FitOutcome& o) { return matrix_array(o.fit.reconstruction.fit.covariance); })
      .def_property_readonly("correlation",
                             [](const FitOutcome& o) { return matrix_array(o.fit.reconstruction.fit.correlation); })
      .def_property_readonly("sigma_nT", [](const FitOutcome& o) { return o.fit.reconstruction.fit.sigma_nT; })
      .def_property_readonly("bias_nT",
                             [](const FitOutcome& o) {
                               const Eigen::Vector3d& b = o.fit.reconstruction.fit.bias_nT;
                               return make_array({b[0], b[1], b[2]}, {3}, {});
                             })
      .def_property_readonly("converged", [](const FitOutcome& o) { return o.fit.reconstruction.fit.converged; })
      .def_property_readonly("iterations", [](const FitOutcome& o) { return o.fit.reconstruction.fit.iterations; })
      .def_property_readonly("N", [](const FitOutcome& o) { return o.fit.reconstruction.fit.N; })
      .def_property_readonly("t1", [](const FitOutcome& o) { return to_datetime64(o.fit.reconstruction.fit.t1); })
      .def_property_readonly("tN", [](const FitOutcome& o) { return to_datetime64(o.fit.reconstruction.fit.tN); })
      .def_property_readonly(
          "used",
          [](const FitOutcome& o) {
            const std::vector<std::size_t>& u = o.fit.reconstruction.used;
            py::array_t<std::int64_t> out(static_cast<py::ssize_t>(u.size()));
            std::copy(u.begin(), u.end(), out.mutable_data());
            return out;
          },
          "Indices (into the session's samples) of the samples the fit used.")
      .def_property_readonly(
          "warnings",
          [](const FitOutcome& o) { return json_to_python(nlohmann::json::parse(o.report_json)["warnings"]); })
      .def_property_readonly("diagnostics",
                             [](const FitOutcome& o) {
                               py::dict d = json_to_python(nlohmann::json::parse(o.report_json)["diagnostics"]);
                               d["sigma_fit_nT"] = o.fit.reconstruction.fit.sigma_nT;
                               d["sigma_noise_nT"] = o.fit.reconstruction.diagnostics.noise.value_nT;
                               d["converged"] = o.fit.reconstruction.fit.converged;
                               return d;
                             })
      .def_property_readonly(
          "notes", [](const FitOutcome& o) { return o.fit.notes; },
          "What was done beyond the plain fit (an initial state carried forward to t1).")
      .def_property_readonly("suspect", [](const FitOutcome& o) { return o.fit.reconstruction.diagnostics.suspect; })
      .def_property_readonly(
          "motion", [](const FitOutcome& o) { return motion_columns(o.motion, o.session->t1(), true); },
          "Motion at the samples used: time, t_s, q0..q3 (B -> TEME), omega1..3_rad_s (B), psi/theta/phi_rad "
          "(3-1-3 of B relative to the orbit frame), delta_rad, h1..3_model_nT (D, bias included), res1..3_nT, "
          "q_gcrf0..3, q_lvlh0..3.")
      .def("attitude_at", &attitude_at, py::arg("times"),
           R"(The reconstructed motion at `times` (ISO-8601 UTC strings, datetime64 or unix seconds; any order,
inside [t1, tN]) from the integrator's dense output, as `magrec fit --step` computes motion-grid.csv.
Returns the columns of `motion` without the model field and residuals.)")
      .def(
          "report_json", [](const FitOutcome& o) { return o.report_json; },
          "The report.json text, byte for byte what `magrec fit` writes for the same inputs and options.")
      .def(
          "report", [](const FitOutcome& o) { return json_to_python(nlohmann::json::parse(o.report_json)); },
          "report.json as a dict.")
      .def(
          "write",
          [](const FitOutcome& o, const py::object& out_dir, const std::optional<double>& step_s, const py::object& aem,
             const std::string& frame) {
            const std::string dir = py::str(py::module_::import("os").attr("fspath")(out_dir));
            const std::string aem_path = aem.is_none() ? "" : py::str(py::module_::import("os").attr("fspath")(aem));
            py::gil_scoped_release no_gil;
            write_outputs(o, dir, step_s, aem_path, frame);
          },
          py::arg("out_dir"), py::kw_only(), py::arg("step_s") = py::none(), py::arg("aem") = py::none(),
          py::arg("frame") = "TEME",
          R"(Writes report.json and motion.csv into out_dir, as `magrec fit --out out_dir`; with step_s also
motion-grid.csv (the motion every step_s seconds, as --step), with aem also a CCSDS AEM of the attitude
relative to frame "TEME" or "GCRF" (on the grid when step_s is given), as --aem and --frame.)")
      .def(
          "plot",
          [](const FitOutcome& o, const py::object& out_dir) {
            const std::string dir = py::str(py::module_::import("os").attr("fspath")(out_dir));
            PlotRun run;
            {
              py::gil_scoped_release no_gil;
              write_outputs(o, dir, std::nullopt, "", "TEME");
              run = run_plot_script(dir);
            }
            if (!run.ok) {
              if (run.exit_code == 2) throw InputError(run.output);
              throw std::runtime_error(run.message);
            }
            py::list files;
            for (const char* name : {"fit.png", "fit.pdf", "correlation.png"}) files.append(out_file(dir, name));
            return files;
          },
          py::arg("out_dir"),
          R"(Writes report.json, motion.csv and the figures fit.png, fit.pdf, correlation.png into out_dir
(python/magrec_plot.py with /usr/bin/python3 and matplotlib, as `magrec plot`); returns the figures' paths.)")
      .def("__repr__", [](const FitOutcome& o) {
        const FitResult& r = o.fit.reconstruction.fit;
        return "<magrec.Reconstruction N=" + std::to_string(r.N) +
               " sigma=" + py::repr(py::float_(r.sigma_nT)).cast<std::string>() + " nT " +
               (o.fit.reconstruction.diagnostics.suspect ? "suspect" : "good") + (r.converged ? "" : " not converged") +
               ">";
      });
}

}  // namespace magrec::python
