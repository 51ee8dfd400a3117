// report.json writer and `--initial` reader (schema in report_json.hpp; rad, rad/s, seed units, nT).
#include "magrec/io/report_json.hpp"

#include <fmt/format.h>

#include <cmath>
#include <fstream>
#include <sstream>

#include "magrec/core/angle_units.hpp"
#include "magrec/core/atomic_file.hpp"
#include "magrec/core/error.hpp"
#include "magrec/core/read_file.hpp"
#include "magrec/estimate/correlation_diagnosis.hpp"
#include "magrec/version.hpp"

namespace magrec {

namespace {

nlohmann::json number_or_null(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

nlohmann::json matrix_json(const Eigen::MatrixXd& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    nlohmann::json row = nlohmann::json::array();
    for (Eigen::Index j = 0; j < m.cols(); ++j) row.push_back(number_or_null(m(i, j)));
    rows.push_back(row);
  }
  return rows;
}

int line_of_offset(std::string_view text, std::size_t offset) {
  int line = 1;
  for (std::size_t i = 0; i < offset && i < text.size(); ++i) {
    if (text[i] == '\n') ++line;
  }
  return line;
}

// The line where `"key"` first appears after `from` (best effort, for messages).
int line_of_key(std::string_view text, std::string_view key) {
  const std::string quoted = "\"" + std::string(key) + "\"";
  const std::size_t pos = text.find(quoted);
  return pos == std::string_view::npos ? 0 : line_of_offset(text, pos);
}

}  // namespace

nlohmann::json priors_to_json(const PriorSummary& p) {
  if (p.empty()) return nullptr;
  nlohmann::json terms = nlohmann::json::object();
  for (const PriorTerm& t : p.terms)
    terms[t.name] = {{"prior_value", t.prior_value},
                     {"prior_sigma", t.prior_sigma},
                     {"value", t.value},
                     {"sigma", number_or_null(t.sigma)},
                     {"sigma_data_only", number_or_null(t.sigma_data_only)},
                     {"prior_share", number_or_null(t.prior_share)},
                     {"unit", t.unit}};
  return {{"given", p.given},
          {"parameters", terms},
          {"weighed_with_sigma_nT", p.noise_nT},
          {"agreement",
           {{"chi2", p.agreement_chi2},
            {"degrees_of_freedom", p.agreement_dof},
            {"p_value", p.agreement_p_value},
            {"conflict", p.conflict}}}};
}

nlohmann::json gyro_fusion_to_json(const FitResult& r) {
  const GyroFusionResult& g = r.gyro;
  if (!g.used) return nullptr;
  const auto deg3 = [](const Eigen::Vector3d& v) {
    return nlohmann::json::array(
        {number_or_null(v[0] * kDegPerRad), number_or_null(v[1] * kDegPerRad), number_or_null(v[2] * kDegPerRad)});
  };
  nlohmann::json sigmas = nlohmann::json::object();
  const auto& units = fit_parameter_units();
  for (std::size_t c = 0; c < r.free_indices.size() && c < g.sigma_magnetometer_only.size(); ++c) {
    const auto k = static_cast<std::size_t>(r.free_indices[c]);
    sigmas[r.parameter_order[c]] = {{"sigma", number_or_null(r.sigma[k])},
                                    {"sigma_magnetometer_only", number_or_null(g.sigma_magnetometer_only[c])},
                                    {"unit", units[k]}};
  }
  return {{"samples", g.samples},
          {"frame", "device"},
          {"model", "omega_gyro = A omega_B + constant bias + white noise"},
          {"sigma_deg_s", g.sigma_rad_s * kDegPerRad},
          {"sigma_source", g.sigma_estimated ? "estimated (residual RMS, iterated with the magnetometer's)" : "given"},
          {"residual_sigma_deg_s", g.residual_sigma_rad_s * kDegPerRad},
          {"weight_nT_per_deg_s", g.weight_nT_per_rad_s / kDegPerRad},
          {"weight_passes", g.weight_passes},
          {"bias_deg_s", deg3(g.bias_rad_s)},
          {"bias_sigma_deg_s", deg3(g.bias_sigma_rad_s)},
          {"rms_deg_s", deg3(g.rms_rad_s)},
          {"parameters", sigmas}};
}

namespace {

// "calibration": the linear terms of the measurement model (S, bias, drift) with their statistics.
nlohmann::json calibration_json(const FitResult& r) {
  const CalibrationResult& c = r.calibration;
  const auto vector3 = [](const Eigen::Vector3d& v) {
    return nlohmann::json::array({number_or_null(v[0]), number_or_null(v[1]), number_or_null(v[2])});
  };
  const auto vector_json = [](const Eigen::VectorXd& v) {
    nlohmann::json out = nlohmann::json::array();
    for (Eigen::Index i = 0; i < v.size(); ++i) out.push_back(number_or_null(v[i]));
    return out;
  };
  nlohmann::json j;
  j["mode"] = std::string(calibration_name(c.mode));
  j["chosen_by"] = c.chosen_by.empty() ? nlohmann::json(nullptr) : nlohmann::json(c.chosen_by);
  j["constraint"] = c.constraint.empty() ? nlohmann::json(nullptr) : nlohmann::json(c.constraint);
  j["matrix"] = matrix_json(c.matrix);
  j["matrix_sigma"] = matrix_json(c.matrix_sigma);
  j["bias_drift"] = c.bias_drift;
  j["bias_drift_nT_s"] = c.bias_drift ? vector3(c.drift_nT_s) : nlohmann::json(nullptr);
  j["bias_drift_sigma_nT_s"] = c.bias_drift ? vector3(c.drift_sigma_nT_s) : nlohmann::json(nullptr);
  j["bias_sigma_nT"] = vector3(r.bias_sigma_nT);
  nlohmann::json regressors = nlohmann::json::array();
  const auto first = static_cast<Eigen::Index>(c.terms.size() - 3 * c.regressors.size());
  for (std::size_t k = 0; k < c.regressors.size(); ++k) {
    const Eigen::Index at = first + 3 * static_cast<Eigen::Index>(k);
    regressors.push_back({{"name", c.regressors[k].first},
                          {"unit", c.regressors[k].second},
                          {"coefficient_nT_per_unit", vector3(c.value.segment<3>(at))},
                          {"sigma_nT_per_unit", vector3(c.sigma.segment<3>(at))}});
  }
  j["bias_regressors"] = regressors;
  j["terms"] = c.terms;
  j["held"] = c.held;
  j["values"] = vector_json(c.value);
  j["sigma"] = vector_json(c.sigma);
  j["covariance"] = matrix_json(c.covariance);
  j["correlation"] = matrix_json(c.correlation);
  j["correlation_with_parameters"] = matrix_json(c.correlation_with_parameters);
  if (std::isfinite(c.selection_statistic)) {
    j["selection"] = {{"phi_none_nT2", number_or_null(c.phi_none_nT2)},
                      {"phi_symmetric_nT2", number_or_null(c.phi_symmetric_nT2)},
                      {"statistic", number_or_null(c.selection_statistic)},
                      {"threshold", number_or_null(c.selection_threshold)}};
  }
  return j;
}

}  // namespace

nlohmann::json report_to_json(const FitResult& r, const ReportContext& context) {
  nlohmann::json j;
  j["magrec_version"] = kVersionString;
  j["N"] = r.N;
  j["t1"] = r.t1.iso8601(3);
  j["tN"] = r.tN.iso8601(3);
  j["sigma_nT"] = number_or_null(r.sigma_nT);
  j["phi_nT2"] = number_or_null(r.phi_nT2);
  j["degrees_of_freedom"] = number_or_null(r.degrees_of_freedom);
  j["bias_nT"] = {r.bias_nT[0], r.bias_nT[1], r.bias_nT[2]};
  j["converged"] = r.converged;
  j["iterations"] = r.iterations;
  nlohmann::json params = nlohmann::json::object();
  const auto& names = fit_parameter_names();
  const auto& units = fit_parameter_units();
  for (int index : report_parameter_indices()) {
    const auto k = static_cast<std::size_t>(index);
    params[names[k]] = {{"value", r.value[k]},
                        {"sigma", r.free[k] ? number_or_null(r.sigma[k]) : nlohmann::json(nullptr)},
                        {"unit", units[k]}};
  }
  if (r.parameters.torque_axis != 0) {
    // The constant torque about its axis, also in deg/s² (M = epsilon I_k in N·m with I_k in kg m²).
    const auto k = static_cast<std::size_t>(kEpsilon);
    const nlohmann::json sigma = r.free[k] ? number_or_null(r.sigma[k]) : nlohmann::json(nullptr);
    params["epsilon"] = {{"value", r.value[k]},
                         {"sigma", sigma},
                         {"unit", units[k]},
                         {"axis", r.parameters.torque_axis},
                         {"value_deg_s2", r.value[k] * kDegPerRad},
                         {"sigma_deg_s2", sigma.is_null() ? sigma : nlohmann::json(r.sigma[k] * kDegPerRad)}};
    // Its rate (a torque ramp epsilon + epsilon_rate t, t since t1), when the fit has one.
    const auto kr = static_cast<std::size_t>(kEpsilonRate);
    if (r.free[kr] || r.value[kr] != 0.0) {
      const nlohmann::json sigma_rate = r.free[kr] ? number_or_null(r.sigma[kr]) : nlohmann::json(nullptr);
      params["epsilon_rate"] = {
          {"value", r.value[kr]},
          {"sigma", sigma_rate},
          {"unit", units[kr]},
          {"axis", r.parameters.torque_axis},
          {"value_deg_s3", r.value[kr] * kDegPerRad},
          {"sigma_deg_s3", sigma_rate.is_null() ? sigma_rate : nlohmann::json(r.sigma[kr] * kDegPerRad)}};
    }
  }
  j["parameters"] = params;
  nlohmann::json omega_sigma = nlohmann::json::array();
  for (int i = 0; i < 3; ++i) {
    const auto k = static_cast<std::size_t>(kOmega1 + i);
    omega_sigma.push_back(r.free[k] ? number_or_null(r.sigma[k]) : nlohmann::json(nullptr));
  }
  const Eigen::Vector3d& w = r.initial_state.omega_body_rad_s;
  const Quaternion4& q = r.initial_state.q_body_to_teme;
  j["initial_state"] = {{"t1", r.t1.iso8601(3)},
                        {"omega_rad_s", {w[0], w[1], w[2]}},
                        {"quaternion", {q[0], q[1], q[2], q[3]}},
                        {"omega_sigma_rad_s", omega_sigma}};
  // What was held fixed and what the data could not determine (both have "sigma": null).
  j["fixed"] = fixed_parameter_names(r);
  nlohmann::json undetermined = nlohmann::json::array();
  for (const UndeterminedParameter& u : diagnose_correlations(r, FitOptions{}.correlation_warning).undetermined)
    undetermined.push_back({{"name", u.name}, {"reason", u.reason}});
  j["undetermined"] = undetermined;
  j["parameter_order"] = r.parameter_order;
  j["covariance"] = matrix_json(r.covariance);
  j["correlation"] = matrix_json(r.correlation);
  j["calibration"] = calibration_json(r);
  if (context.tle != nullptr) {
    const Tle& t = *context.tle;
    const UtcInstant middle = r.t1.plus_seconds(0.5 * r.tN.seconds_since(r.t1));
    j["tle"] = {{"name", t.name},
                {"catalog_number", t.catalog_number},
                {"epoch", t.epoch.iso8601(3)},
                {"age_days", middle.seconds_since(t.epoch) / 86400.0},
                {"line1", t.line1},
                {"line2", t.line2}};
  } else {
    j["tle"] = nullptr;
  }
  nlohmann::json warnings = r.warnings;
  for (const auto& w_text : context.extra_warnings) warnings.push_back(w_text);
  j["warnings"] = warnings;
  for (const auto& [key, value] : context.extra.items()) j[key] = value;
  return j;
}

nlohmann::json diagnostics_to_json(const FitDiagnostics& d, const std::vector<RejectedRecord>& rejected) {
  const auto triple = [](const std::array<double, 3>& v) {
    return nlohmann::json::array({number_or_null(v[0]), number_or_null(v[1]), number_or_null(v[2])});
  };
  nlohmann::json list = nlohmann::json::array();
  for (const RejectedRecord& r : rejected) {
    list.push_back({{"time", r.time.iso8601(3)},
                    {"line", r.line > 0 ? nlohmann::json(r.line) : nlohmann::json(nullptr)},
                    {"reason", r.reason}});
  }
  return {{"residual_rms_nT", triple(d.residual_rms_nT)},
          {"lag1_autocorrelation", triple(d.lag1_autocorrelation)},
          {"whiteness",
           {{"test", "Ljung-Box"},
            {"lags", d.whiteness_lags},
            {"statistic", number_or_null(d.whiteness_statistic)},
            {"p_value", number_or_null(d.whiteness_p_value)}}},
          {"noise_nT",
           {{"value", number_or_null(d.noise.value_nT)},
            {"per_axis", triple(d.noise.per_axis_nT)},
            {"resolved", d.noise.resolved},
            {"method", d.noise.method}}},
          {"sigma_ratio", number_or_null(d.sigma_ratio)},
          {"samples_rejected", d.samples_rejected},
          {"samples_downweighted", d.samples_downweighted},
          {"omega_body_cone_deg", number_or_null(d.omega_body_cone_deg)},
          {"rejected", list},
          {"verdict", d.suspect ? "suspect" : "good"},
          {"reason", d.reason}};
}

void write_report_json(const std::string& path, const FitResult& result, const ReportContext& context) {
  write_file_atomically(path, report_to_json(result, context).dump(1) + "\n");
}

InitialValues parse_initial_json(std::string_view text, std::string_view source) {
  const std::string file(source);
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw InputError(InputLocation{file, line_of_offset(text, e.byte > 0 ? e.byte - 1 : 0), ""},
                     std::string("not valid JSON: ") + e.what());
  } catch (const nlohmann::json::exception& e) {  // e.g. out_of_range 406: a number such as 1e400
    throw InputError(InputLocation{file, 0, ""}, std::string("not usable JSON: ") + e.what());
  }
  if (!j.is_object()) throw InputError(InputLocation{file, 1, ""}, "expected a JSON object");
  InitialValues out;
  auto number = [&](const nlohmann::json& v, const std::string& field) {
    const nlohmann::json* p = &v;
    if (v.is_object()) {
      if (!v.contains("value")) throw InputError(InputLocation{file, line_of_key(text, field), field}, "no \"value\"");
      p = &v.at("value");
    }
    if (!p->is_number()) throw InputError(InputLocation{file, line_of_key(text, field), field}, "not a number");
    const double d = p->get<double>();
    if (!std::isfinite(d)) throw InputError(InputLocation{file, line_of_key(text, field), field}, "not finite");
    return d;
  };
  auto vector = [&](const nlohmann::json& parent, const std::string& key, std::size_t size) {
    const std::string field = "initial_state." + key;
    if (!parent.contains(key))
      throw InputError(InputLocation{file, line_of_key(text, "initial_state"), field}, "missing");
    const auto& v = parent.at(key);
    if (!v.is_array() || v.size() != size) {
      throw InputError(InputLocation{file, line_of_key(text, key), field}, fmt::format("expected {} numbers", size));
    }
    Eigen::VectorXd x(static_cast<Eigen::Index>(size));
    for (std::size_t i = 0; i < size; ++i) x[static_cast<Eigen::Index>(i)] = number(v[i], key);
    return x;
  };

  // The torque axis: parameters.epsilon.axis, else options.torque_axis (a report's; null: none).
  auto axis_of = [&](const nlohmann::json& v, const std::string& field) {
    if (!v.is_number_integer() || v.get<long long>() < 1 || v.get<long long>() > 3)
      throw InputError(InputLocation{file, line_of_key(text, "axis"), field}, "expected 1, 2 or 3");
    return static_cast<int>(v.get<long long>());
  };
  int torque_axis = 0;
  if (j.contains("options") && j.at("options").is_object() && j.at("options").contains("torque_axis") &&
      !j.at("options").at("torque_axis").is_null())
    torque_axis = axis_of(j.at("options").at("torque_axis"), "options.torque_axis");
  auto packed = pack_parameters(out.guess.state, out.guess.parameters);
  if (j.contains("parameters")) {
    const auto& p = j.at("parameters");
    if (!p.is_object())
      throw InputError(InputLocation{file, line_of_key(text, "parameters"), "parameters"}, "expected an object");
    for (const auto& [key, value] : p.items()) {
      const int index = fit_parameter_index(key);
      if (index < kP1) {
        throw InputError(InputLocation{file, line_of_key(text, key), "parameters." + key},
                         "unknown parameter (expected lambda, mu, epsilon, epsilon_rate, gamma, alpha, beta, p1, p2, "
                         "p3)");
      }
      packed[index] = number(value, key);
      out.given[static_cast<std::size_t>(index)] = true;
      if (index == kEpsilon && value.is_object() && value.contains("axis")) {
        const int axis = axis_of(value.at("axis"), "parameters.epsilon.axis");
        if (torque_axis != 0 && axis != torque_axis)
          throw InputError(InputLocation{file, line_of_key(text, "axis"), "parameters.epsilon.axis"},
                           fmt::format("is {} but options.torque_axis is {}", axis, torque_axis));
        torque_axis = axis;
      }
    }
  }
  if (out.given[kEpsilon] && torque_axis == 0)
    throw InputError(InputLocation{file, line_of_key(text, "epsilon"), "parameters.epsilon"},
                     "a constant torque needs its axis: {\"value\": ..., \"axis\": 1|2|3} (or options.torque_axis)");
  if (out.given[kEpsilonRate] && torque_axis == 0)
    throw InputError(InputLocation{file, line_of_key(text, "epsilon_rate"), "parameters.epsilon_rate"},
                     "a torque rate needs the torque's axis (parameters.epsilon.axis or options.torque_axis)");
  out.guess.parameters.torque_axis = torque_axis;
  if (j.contains("initial_state")) {
    const auto& s = j.at("initial_state");
    if (!s.is_object()) {
      throw InputError(InputLocation{file, line_of_key(text, "initial_state"), "initial_state"}, "expected an object");
    }
    const Eigen::VectorXd omega = vector(s, "omega_rad_s", 3);
    const Eigen::VectorXd q = vector(s, "quaternion", 4);
    if (!(q.norm() > 0.5 && q.norm() < 2.0)) {
      throw InputError(InputLocation{file, line_of_key(text, "quaternion"), "initial_state.quaternion"},
                       fmt::format("not a unit quaternion (norm {})", q.norm()));
    }
    packed.segment<3>(kOmega1) = omega;
    out.guess.state.q_body_to_teme = q / q.norm();
    out.has_initial_state = true;
    for (int i = 0; i < 6; ++i) out.given[static_cast<std::size_t>(i)] = true;
    if (s.contains("t1")) {
      if (!s.at("t1").is_string()) {
        throw InputError(InputLocation{file, line_of_key(text, "t1"), "initial_state.t1"}, "expected a time string");
      }
      try {
        out.t1 = UtcInstant::parse(s.at("t1").get<std::string>());
      } catch (const InputError& e) {
        throw InputError(InputLocation{file, line_of_key(text, "t1"), "initial_state.t1"}, e.description());
      }
    }
  }
  unpack_parameters(packed, out.guess.state, out.guess.parameters);
  return out;
}

InitialValues read_initial_json(const std::string& path) {
  return parse_initial_json(read_file_text(path, "initial file"), path);
}

}  // namespace magrec
