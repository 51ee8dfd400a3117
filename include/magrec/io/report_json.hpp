// report.json (docs/design.md §4.3) from a FitResult, and the `--initial` reader.
//
// The report's schema: {"N", "t1", "tN", "sigma_nT", "bias_nT":[3], "converged", "iterations",
// "parameters": {"lambda"|"mu"|"gamma"|"alpha"|"beta"|"p1"|"p2"|"p3": {"value", "sigma", "unit"}}
//   (with a torque axis also "epsilon": {"value", "sigma", "unit": "rad/s^2", "axis": 1|2|3,
//   "value_deg_s2", "sigma_deg_s2"}, and with a torque rate "epsilon_rate": {"value", "sigma",
//   "unit": "rad/s^3", "axis", "value_deg_s3", "sigma_deg_s3"}),
// "initial_state": {"t1", "omega_rad_s":[3], "quaternion":[4], "omega_sigma_rad_s":[3]},
// "parameter_order":[...], "covariance":[[...]], "correlation":[[...]], "tle": {...},
// "calibration": {...}, "warnings":[...]}. Angles in rad, ω in rad/s (B frame), p in seed units, h in nT (D frame), the
// quaternion B -> TEME scalar first. A fixed (or undetermined) parameter has "sigma": null;
// `parameter_order` names the free degrees of freedom (theta1..3 = attitude rotation vector at t1,
// omega1..3, p1..3, lambda, mu, gamma, alpha, beta), the rows of `covariance`/`correlation`.
//
// "calibration" (the linear terms of the measurement model h = S A h° + Δ + Δ' t, fit.hpp):
// {"mode": "none"|"scale"|"symmetric"|"full", "chosen_by": text|null, "constraint": text|null,
//  "matrix": [[3]x3] (S, dimensionless), "matrix_sigma": [[3]x3] (null: not estimated),
//  "bias_drift": bool, "bias_drift_nT_s": [3]|null, "bias_drift_sigma_nT_s": [3]|null,
//  "bias_sigma_nT": [3], "terms": [names], "held": [bool], "values": [...], "sigma": [...],
//  "covariance": [[...]], "correlation": [[...]] (terms x terms),
//  "correlation_with_parameters": [[...]] (terms x parameter_order),
//  "selection": {"phi_none_nT2", "phi_symmetric_nT2", "statistic", "threshold"} (default rule only)}.
//
// The `--initial` reader accepts a report or a `truth.json`: `parameters` with each entry a
// number or {"value": number}, and optionally `initial_state` with `omega_rad_s` and
// `quaternion` (and `t1`). A constant torque needs its axis, from parameters.epsilon.axis or a
// report's options.torque_axis (guess.parameters.torque_axis; 0 when there is none). Errors are
// InputError naming file, line and field.
#pragma once

#include <array>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "magrec/estimate/fit.hpp"
#include "magrec/estimate/fit_diagnostics.hpp"
#include "magrec/orbit/tle.hpp"

namespace magrec {

// What the report needs beyond the fit itself.
struct ReportContext {
  const Tle* tle = nullptr;                         // the set used; written as "tle": {...} (null if absent)
  std::vector<std::string> extra_warnings;          // e.g. the TLE age warning, appended to the fit's
  nlohmann::json extra = nlohmann::json::object();  // further top-level blocks ("diagnostics", "search", ...)
};

// A sample excluded from the fit, as the report lists it.
struct RejectedRecord {
  UtcInstant time;
  int line = 0;  // in the measurements file (0: unknown)
  std::string reason;
};
// The report's "diagnostics" block (schema in docs/cli.md): per-axis residual RMS and lag-1
// autocorrelation, the Ljung-Box whiteness test, the model-free noise estimate, σ_fit/σ_noise, the
// samples rejected (listed) and down-weighted, the verdict and its reason.
nlohmann::json diagnostics_to_json(const FitDiagnostics& d, const std::vector<RejectedRecord>& rejected);

nlohmann::json report_to_json(const FitResult& result, const ReportContext& context = {});

// report.json's "priors" (docs/cli.md): null without priors; else the texts given, per parameter
// the prior, the posterior and the data's own σ, and the agreement test.
nlohmann::json priors_to_json(const PriorSummary& priors);
// report.json's "gyro_fusion" (docs/cli.md): null unless the fit used a gyro as data; else its
// samples, σ (given or estimated), weight, bias with σ, residual RMS per axis [deg/s], and each
// free parameter's σ with both sensors and with the magnetometer alone.
nlohmann::json gyro_fusion_to_json(const FitResult& fit);
// Writes report_to_json() with 1-space indentation; throws InputError if the file cannot be written.
void write_report_json(const std::string& path, const FitResult& result, const ReportContext& context = {});

struct InitialValues {
  InitialGuess guess;                           // defaults where the file says nothing
  bool has_initial_state = false;               // omega_rad_s and quaternion were both given
  std::array<bool, kNumFitParameters> given{};  // which degrees of freedom the file set (θ: with the state)
  std::optional<UtcInstant> t1;                 // initial_state.t1 if present
};

InitialValues parse_initial_json(std::string_view text, std::string_view source = "<string>");
InitialValues read_initial_json(const std::string& path);

}  // namespace magrec
