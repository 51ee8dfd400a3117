// fit_session() and the outputs of a fit (pipeline/session_fit.hpp).
#include "magrec/pipeline/session_fit.hpp"
#include "magrec/estimate/inertia_excitation.hpp"
#include "magrec/pipeline/bias_regressors.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>

#include <fmt/format.h>

#include "magrec/core/angle_units.hpp"
#include "magrec/core/atomic_file.hpp"
#include "magrec/core/error.hpp"
#include "magrec/core/sha256.hpp"
#include "magrec/dynamics/device_matrix.hpp"

namespace magrec {
namespace {

// The state of an initial file given at `from` (before the session's first sample `to`, e.g. the
// report of an earlier part of the session), carried forward with its own parameters. Backwards
// is refused: the integrator runs forward only, and a report's motion.csv already holds the
// states inside its own interval.
RotationalState carry_initial_state(const UtcInstant& from, const UtcInstant& to, const InitialGuess& guess,
                                    const Session& session, const FitConfig& config, const std::string& source) {
  const double dt_s = to.seconds_since(from);
  if (dt_s < 0)
    throw InputError(InputLocation{source, 0, "initial_state.t1"},
                     fmt::format("is {}, after the first measurement in the interval ({}); the state can only be "
                                 "carried forward: use --from {} or later, or start from the global search",
                                 from.iso8601(3), to.iso8601(3), from.iso8601(3)));
  if (dt_s > 3.0 * 86400.0)
    throw InputError(InputLocation{source, 0, "initial_state.t1"},
                     fmt::format("is {:.1f} days before the first measurement ({}); carrying an attitude that far "
                                 "is not meaningful: start from the global search",
                                 dt_s / 86400.0, to.iso8601(3)));
  SessionEnvironmentOptions env_options;
  env_options.dut1_s = config.dut1_s;
  auto environment = std::make_shared<SessionEnvironment>(Sgp4(session.tle(), config.gravity, config.opsmode),
                                                          session.field(), from, dt_s, env_options);
  const MeasurementModel carry(environment, {0.0, dt_s}, config.integrator);
  return carry.propagate(guess.state, guess.parameters).back();
}

}  // namespace

FitOptions model_fit_options(const SessionFitOptions& options) {
  FitOptions fit = options.config.options;
  fit.fixed = fixed_in_model_units(fit.fixed, options.config.inertia, options.fix_source);
  return fit;
}

namespace {

// The start from an initial file, checked against the fixed set and carried to t1.
InitialGuess initial_guess_from_file(const Session& session, const SessionFitOptions& options,
                                     std::vector<std::string>& notes) {
  const std::string& path = options.initial_path;
  const InitialValues init =
      options.initial_text ? parse_initial_json(*options.initial_text, path) : read_initial_json(path);
  InitialGuess guess = init.guess;
  if (!inertia_ratios_physical(guess.parameters.lambda, guess.parameters.mu))
    throw InputError(InputLocation{path, 0, "parameters.lambda"},
                     fmt::format("lambda = {}, mu = {} are not physical inertia ratios (I1 = lambda, I2 = 1 + "
                                 "lambda mu, I3 = 1 must be positive and obey the triangle inequalities)",
                                 guess.parameters.lambda, guess.parameters.mu));
  check_fixed_with_initial(model_fit_options(options).fixed, guess.parameters, options.fix_source);
  if (!init.has_initial_state)
    throw InputError(
        InputLocation{path, 0, "initial_state"},
        "needs omega_rad_s and quaternion to start a fit from it (or omit --initial for the global search)");
  if (init.t1 && std::abs(init.t1->seconds_since(session.t1())) > 1e-3) {
    guess.state = carry_initial_state(*init.t1, session.t1(), guess, session, options.config, path);
    notes.push_back(fmt::format("initial state propagated from {} to the first measurement {} ({:.1f} s)",
                                init.t1->iso8601(3), session.t1().iso8601(3), session.t1().seconds_since(*init.t1)));
  }
  return guess;
}

}  // namespace

void check_session_fit_options(const SessionFitOptions& options) {
  const FitOptions fit = model_fit_options(options);
  fit.fixed.mask();
  check_fixed_values(fit.fixed, options.fix_source);
  if (fit.torque_axis < 0 || fit.torque_axis > 3)
    throw InputError(InputLocation{"", 0, "--torque-axis"}, "must be 1, 2 or 3");
  if (options.initial_path.empty()) {
    require_fixed_values(fit.fixed, options.fix_source);
    // A value for epsilon needs an axis (the file may give one).
    (void)fit_fixed_mask(fit.fixed, fit.torque_axis, false);
    if (fit.torque_rate && fit.torque_axis == 0)
      throw InputError(InputLocation{"", 0, "--torque-rate"}, "needs a torque axis: add --torque-axis 1|2|3");
  }
  if (fit.robust_loss == RobustLoss::kNone && fit.robust_scale_nT != 0.0)
    throw InputError(InputLocation{"", 0, "--robust-scale"},
                     "has no effect without a robust loss: add --robust huber or --robust cauchy");
  if (fit.robust_loss != RobustLoss::kNone && !(fit.robust_scale_nT >= 0.0))
    throw InputError(InputLocation{"", 0, "--robust-scale"}, "must be > 0 nT (omit it for the automatic scale)");
  if (options.search_budget_s && !(*options.search_budget_s > 0.0))
    throw InputError(InputLocation{"", 0, "--search-budget"}, "must be > 0 s");
  if (options.max_search_rounds < 1) throw InputError(InputLocation{"", 0, "--search-rounds"}, "must be at least 1");
  if (!(options.config.gyro_sigma_rad_s >= 0.0) || !std::isfinite(options.config.gyro_sigma_rad_s))
    throw InputError(InputLocation{"", 0, "--gyro-sigma"}, "must be > 0 deg/s (omit it to estimate the noise)");
  if (options.config.gyro_sigma_rad_s != 0.0 && !options.config.use_gyro)
    throw InputError(InputLocation{"", 0, "--gyro-sigma"},
                     "has no effect without --use-gyro (the gyro check does not weigh the gyro)");
  if (options.config.use_gyro && options.config.estimate_time_offset)
    throw InputError(InputLocation{"", 0, "--use-gyro"},
                     "cannot be combined with --estimate-time-offset yet (the offset's profile is of the "
                     "magnetometer's Phi alone): estimate the offset without --use-gyro");
}

SessionFit fit_session(const Session& session, const SessionFitOptions& options) {
  check_session_fit_options(options);
  SessionFit out;
  std::optional<InitialGuess> start;
  ReconstructOptions reconstruct_options;
  if (!options.initial_path.empty()) {
    start = initial_guess_from_file(session, options, out.notes);
  } else {
    reconstruct_options.search.threads = options.config.threads;
    reconstruct_options.search.seed = options.config.seed;
    reconstruct_options.search.progress = options.progress;
  }
  reconstruct_options.fit = model_fit_options(options);
  reconstruct_options.calibration = options.config.calibration;
  std::vector<std::string> regressor_warnings;
  reconstruct_options.bias_regressors = session_bias_regressors(
      session, options.config.bias, options.config.dut1_s, reconstruct_options.fit.bias_drift, &regressor_warnings);
  if (options.config.use_gyro) {
    const std::optional<SessionGyro>& g = session.gyro();
    if (!g)
      throw InputError(InputLocation{"", 0, "--use-gyro"},
                       "needs the gyro's rates: give --gyro FILE (or file under [gyro] in FIT.toml)");
    reconstruct_options.fit.gyro = make_gyro_data(session.environment(), g->t_s, g->omega_device_rad_s,
                                                  options.config.integrator, options.config.gyro_sigma_rad_s);
  }
  if (options.search_budget_s) reconstruct_options.search_budget_s = *options.search_budget_s;
  reconstruct_options.max_search_rounds = options.max_search_rounds;
  reconstruct_options.screen_outliers = options.screen_outliers;
  out.reconstruction = reconstruct(session.environment(), session.t_s(), session.measurements().h_device_nT,
                                   options.config.integrator, start, reconstruct_options);
  out.environment = session.environment();
  if (options.config.estimate_time_offset) {
    out.time_offset = estimate_time_offset(session, options, reconstruct_options, out.reconstruction, out.environment);
    if (!out.time_offset->warning.empty()) out.reconstruction.fit.warnings.push_back(out.time_offset->warning);
  }
  std::vector<std::string>& warnings = out.reconstruction.fit.warnings;
  warnings.insert(warnings.begin(), regressor_warnings.begin(), regressor_warnings.end());
  {
    const FitResult& result = out.reconstruction.fit;
    out.states = out.reconstruction.model->propagate(result.initial_state, result.parameters);
    const InertiaExcitation excitation = inertia_excitation(out.states, result.free[kLambda] || result.free[kMu]);
    out.reconstruction.diagnostics.omega_body_cone_deg = excitation.cone_half_angle_deg;
    if (excitation.weak) warnings.push_back(excitation.warning);
    const ModelParameters& p = result.parameters;
    if (const std::string w =
            transverse_torque_warning(excitation, p.torque_axis, device_matrix(p.gamma_rad, p.alpha_rad, p.beta_rad));
        !w.empty())
      warnings.push_back(w);
  }
  for (const RejectedSample& r : out.reconstruction.rejected)
    out.rejected.push_back({session.measurements().time[r.index], session.line_of(r.index), r.reason});
  if (const std::optional<SessionGyro>& g = session.gyro()) {
    const FitResult& result = out.reconstruction.fit;
    out.gyro = compare_with_gyro(out.environment, options.config.integrator, session.t_s().back(), result.initial_state,
                                 result.parameters, g->t_s, g->omega_device_rad_s);
    out.warnings = gyro_check_warnings(*out.gyro, g->source);
  }
  return out;
}

std::vector<std::string> gyro_check_warnings(const GyroComparison& check, const std::string& gyro_source) {
  std::vector<std::string> out;
  std::string axes;
  for (int i = 0; i < 3; ++i) {
    const double rms_deg_s = check.rms_rad_s[i] * kDegPerRad;
    if (!(rms_deg_s <= kGyroCheckBound_deg_s))
      axes += fmt::format("{}{:.3g} deg/s RMS on axis {}", axes.empty() ? "" : ", ", rms_deg_s, i + 1);
  }
  if (axes.empty()) return out;
  out.push_back(
      fmt::format("gyro check ({}): the reconstructed angular velocity differs from the gyro by {} (more than "
                  "{} deg/s, after a constant gyro bias): the motion found is not the gyro's, or the gyro is "
                  "not aligned with the magnetometer's axes",
                  gyro_source, axes, kGyroCheckBound_deg_s));
  // Magnitudes ~57 apart are a unit mix-up, not a wrong motion.
  const auto m = check.omega_gyro_device_rad_s.cols();
  std::vector<double> gyro_norm, model_norm;
  for (Eigen::Index k = 0; k < m; ++k) {
    gyro_norm.push_back((check.omega_gyro_device_rad_s.col(k) + check.bias_rad_s).norm());
    model_norm.push_back(check.omega_model_device_rad_s.col(k).norm());
  }
  const auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  const double ratio = median(gyro_norm) / median(model_norm);
  if (ratio > 40.0 && ratio < 80.0)
    out.push_back(
        fmt::format("gyro check ({}): the gyro's rates are {:.1f} times the reconstructed ones: a gyro in deg/s "
                    "read as rad/s? (--gyro-units deg/s)",
                    gyro_source, ratio));
  else if (ratio > 1.0 / 80.0 && ratio < 1.0 / 40.0)
    out.push_back(
        fmt::format("gyro check ({}): the gyro's rates are 1/{:.1f} of the reconstructed ones: a gyro in rad/s "
                    "read as deg/s? (--gyro-units rad/s)",
                    gyro_source, 1.0 / ratio));
  return out;
}

nlohmann::json gyro_check_json(const GyroComparison& check, const std::string& gyro_source, bool fitted_to_gyro) {
  const Eigen::Matrix3Xd difference = check.omega_gyro_device_rad_s - check.omega_model_device_rad_s;
  const auto per_axis = [](const Eigen::Vector3d& v_rad_s) {
    return nlohmann::json::array({v_rad_s[0] * kDegPerRad, v_rad_s[1] * kDegPerRad, v_rad_s[2] * kDegPerRad});
  };
  const Eigen::Vector3d max_abs = difference.cwiseAbs().rowwise().maxCoeff();
  return {{"file", gyro_source},
          {"samples_used", check.times_s.size()},
          {"bias_deg_s", per_axis(check.bias_rad_s)},
          {"rms_deg_s", per_axis(check.rms_rad_s)},
          {"rms_total_deg_s", check.rms_rad_s.norm() * kDegPerRad},
          {"max_abs_deg_s", per_axis(max_abs)},
          {"bound_rms_deg_s", kGyroCheckBound_deg_s},
          {"frame", "device"},
          {"independent", !fitted_to_gyro},
          {"table", "gyro-check.csv"}};
}

std::string format_gyro_check_csv(const Session& session, const GyroComparison& check) {
  const SessionGyro& g = *session.gyro();
  std::string out =
      "time,t_s,omega_gyro1_deg_s,omega_gyro2_deg_s,omega_gyro3_deg_s,omega_model1_deg_s,omega_model2_deg_s,"
      "omega_model3_deg_s\n";
  for (std::size_t k = 0; k < check.times_s.size(); ++k) {
    const auto c = static_cast<Eigen::Index>(k);
    const Eigen::Vector3d gyro = check.omega_gyro_device_rad_s.col(c) * kDegPerRad;
    const Eigen::Vector3d model = check.omega_model_device_rad_s.col(c) * kDegPerRad;
    out += fmt::format("{},{:.3f},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f}\n", g.time[check.used[k]].iso8601(3),
                       check.times_s[k], gyro[0], gyro[1], gyro[2], model[0], model[1], model[2]);
  }
  return out;
}

namespace {

// null, I1, or [I1, I2, I3] [kg m^2], as given.
nlohmann::json inertia_options_json(const std::optional<InertiaInput>& inertia) {
  if (!inertia) return nullptr;
  if (!inertia->full) return inertia->I1_kg_m2();
  const Eigen::Vector3d& m = inertia->moments_kg_m2;
  return nlohmann::json::array({m[0], m[1], m[2]});
}

}  // namespace

nlohmann::json session_options_json(const SessionFitOptions& options) {
  const FitConfig& c = options.config;
  const FitOptions& f = c.options;
  nlohmann::json fixed = nlohmann::json::object();
  for (const auto& [name, value] : f.fixed.by_name)
    fixed[name] = value ? nlohmann::json(*value) : nlohmann::json("initial value");
  const char* losses[] = {"none", "huber", "cauchy"};
  const char* gravity[] = {"wgs72old", "wgs72", "wgs84"};
  nlohmann::json columns = nlohmann::json::object();
  for (const auto& [role, name] : c.input.columns) columns[role] = name;
  nlohmann::json gyro_options = nullptr;
  if (!c.gyro_file.empty()) {
    nlohmann::json gyro_columns = nlohmann::json::object();
    for (const auto& [role, name] : c.gyro.columns) gyro_columns[role] = name;
    const TimeFormat gyro_time = c.gyro.time_format.value_or(c.input.time_format);
    gyro_options = {{"file", c.gyro_file},
                    {"columns", gyro_columns},
                    {"units", c.gyro.unit.empty() ? nlohmann::json(nullptr) : nlohmann::json(c.gyro.unit)},
                    {"time_format", gyro_time == TimeFormat::kUnix ? "unix" : "iso"},
                    {"skip_bad_rows", c.gyro.skip_bad_rows},
                    {"use", c.use_gyro},
                    {"sigma_deg_s", c.gyro_sigma_rad_s > 0.0 ? nlohmann::json(c.gyro_sigma_rad_s * kDegPerRad)
                                                             : nlohmann::json("estimated")}};
  }
  std::vector<std::string> prior_texts;
  for (const ParameterPrior& p : f.priors) prior_texts.push_back(p.text);
  return {
      {"fix", fixed},
      {"from", c.from ? nlohmann::json(c.from->iso8601(3)) : nlohmann::json(nullptr)},
      {"to", c.to ? nlohmann::json(c.to->iso8601(3)) : nlohmann::json(nullptr)},
      {"start", options.initial_path.empty() ? "global search" : "initial file"},
      {"seed", c.seed},
      {"max_iterations", f.max_iterations},
      {"robust_loss", losses[static_cast<int>(f.robust_loss)]},
      {"robust_scale_nT",
       f.robust_loss == RobustLoss::kNone
           ? nlohmann::json(nullptr)
           : (f.robust_scale_nT > 0 ? nlohmann::json(f.robust_scale_nT) : nlohmann::json("automatic"))},
      {"calibration",
       c.calibration ? nlohmann::json(std::string(calibration_name(*c.calibration))) : nlohmann::json("auto")},
      {"bias_drift", f.bias_drift},
      {"bias_regressors",
       {{"columns", c.bias.columns},
        {"eclipse", c.bias.eclipse || !c.bias.eclipse_relax_s.empty()},
        {"eclipse_relax_s", c.bias.eclipse_relax_s}}},
      // As given (null: none; the axis of the fit may then come from --initial, parameters.epsilon.axis).
      {"torque_axis", f.torque_axis != 0 ? nlohmann::json(f.torque_axis) : nlohmann::json(nullptr)},
      {"torque_rate", f.torque_rate},
      {"prior", prior_texts},
      {"estimate_time_offset", options.config.estimate_time_offset},
      {"search_budget_s",
       options.search_budget_s ? nlohmann::json(*options.search_budget_s) : nlohmann::json("automatic")},
      {"search_rounds", options.max_search_rounds},
      {"screen_outliers", options.screen_outliers},
      {"integrator",
       {{"relative_tolerance", c.integrator.relative_tolerance},
        {"absolute_tolerance", c.integrator.absolute_tolerance}}},
      {"environment",
       {{"dut1_s", c.dut1_s},
        {"gravity", gravity[static_cast<int>(c.gravity)]},
        {"opsmode", c.opsmode == OpsMode::kImproved ? "i" : "a"},
        {"igrf_coefficients",
         c.igrf_coefficients.empty() ? nlohmann::json("IGRF-14 (bundled)") : nlohmann::json(c.igrf_coefficients)}}},
      {"input",
       {{"columns", columns},
        {"units", c.input.unit.empty() ? nlohmann::json(nullptr) : nlohmann::json(c.input.unit)},
        {"time_format", c.input.time_format == TimeFormat::kUnix ? "unix" : "iso"},
        {"skip_bad_rows", c.input.skip_bad_rows}}},
      {"gyro", gyro_options},
      {"inertia_kg_m2", inertia_options_json(c.inertia)},
  };
}

nlohmann::json physical_json(const FitResult& fit, const InertiaInput& inertia) {
  nlohmann::json out = nlohmann::json::object();
  for (const PhysicalQuantity& q : physical_quantities(fit, inertia))
    out[q.name] = {{"value", q.value},
                   {"sigma", std::isfinite(q.sigma) ? nlohmann::json(q.sigma) : nlohmann::json(nullptr)},
                   {"unit", q.unit},
                   {"given", q.given}};
  if (fit.parameters.torque_axis != 0) out["torque"]["axis"] = fit.parameters.torque_axis;
  return out;
}

nlohmann::json session_report_json(const Session& session, const SessionFit& fit, const SessionFitOptions& options) {
  const Reconstruction& rec = fit.reconstruction;
  ReportContext context;
  context.tle = &session.tle();
  context.extra_warnings = session.warnings();
  context.extra_warnings.insert(context.extra_warnings.end(), fit.warnings.begin(), fit.warnings.end());
  context.extra["diagnostics"] = diagnostics_to_json(rec.diagnostics, fit.rejected);
  if (rec.rounds.empty()) {
    context.extra["search"] = nullptr;
  } else {
    nlohmann::json rounds = nlohmann::json::array();
    for (const SearchRound& sr : rec.rounds)
      rounds.push_back({{"round", sr.round},
                        {"seed", sr.seed},
                        {"schedule", sr.schedule},
                        {"sigma_nT", sr.sigma_nT},
                        {"verdict", sr.suspect ? "suspect" : "good"},
                        {"log", sr.log}});
    // No wall times here: the report is byte-identical whatever the machine and the threads. The
    // budget only decides how many rounds run while the verdict stays suspect; the rounds say
    // which ran (`--search-rounds` repeats them).
    context.extra["search"] = {
        {"budget_s", options.search_budget_s ? nlohmann::json(*options.search_budget_s) : nlohmann::json("automatic")},
        {"rounds", rounds}};
  }
  nlohmann::json inputs = nlohmann::json::array();
  std::vector<SessionInputFile> files = session.inputs();
  if (!options.config_path.empty()) files.push_back(describe_input_file("config", options.config_path));
  if (options.initial_text)  // given as text (Python): recorded from the bytes that were used
    files.push_back({"initial", options.initial_path, options.initial_text->size(), sha256_hex(*options.initial_text)});
  else if (!options.initial_path.empty()) files.push_back(describe_input_file("initial", options.initial_path));
  for (const SessionInputFile& f : files)
    inputs.push_back({{"role", f.role}, {"path", f.path}, {"bytes", f.bytes}, {"sha256", f.sha256}});
  context.extra["inputs"] = inputs;
  context.extra["options"] = session_options_json(options);
  context.extra["physical"] =
      options.config.inertia ? physical_json(rec.fit, *options.config.inertia) : nlohmann::json(nullptr);
  context.extra["priors"] = priors_to_json(rec.fit.prior);
  context.extra["gyro_fusion"] = gyro_fusion_to_json(rec.fit);
  context.extra["time_offset"] =
      fit.time_offset ? nlohmann::json{{"value_s", fit.time_offset->value_s},
                                       {"sigma_s", std::isfinite(fit.time_offset->sigma_s)
                                                       ? nlohmann::json(fit.time_offset->sigma_s)
                                                       : nlohmann::json(nullptr)},
                                       {"convention", "true time = time tag + value_s"},
                                       {"sigma_nT_without", fit.time_offset->sigma_at_zero_nT},
                                       {"fits", fit.time_offset->fits},
                                       {"profile_s_phi_nT2", fit.time_offset->profile},
                                       {"method", "profile of Phi over the offset, every other parameter refitted"}}
                      : nlohmann::json(nullptr);
  context.extra["gyro_check"] =
      fit.gyro ? gyro_check_json(*fit.gyro, session.gyro()->source, rec.fit.gyro.used) : nlohmann::json(nullptr);
  return report_to_json(rec.fit, context);
}

std::vector<MotionRecord> session_motion(const Session& /*session: the fit carries its environment*/,
                                         const SessionFit& fit) {
  return reconstruct_motion(*fit.environment, *fit.reconstruction.model, fit.states, fit.reconstruction.fit);
}

std::vector<MotionRecord> session_motion_on_grid(const Session& session, const SessionFit& fit, double step_s,
                                                 const IntegratorOptions& integrator) {
  return reconstruct_motion_on_grid(fit.environment, fit.reconstruction.fit, step_s, session.t_s().back(), integrator);
}

nlohmann::json write_session_outputs(const Session& session, const SessionFit& fit,
                                     const SessionFitOptions& fit_options, const SessionOutputOptions& output) {
  const auto path = [&](const char* name) { return (std::filesystem::path(output.directory) / name).string(); };
  nlohmann::json report = session_report_json(session, fit, fit_options);
  write_file_atomically(path("report.json"), report.dump(1) + "\n");
  const std::vector<MotionRecord> motion = session_motion(session, fit);
  write_motion_csv(path("motion.csv"), motion);
  if (fit.gyro) {
    write_file_atomically(path("gyro-check.csv"), format_gyro_check_csv(session, *fit.gyro));
  } else {
    std::error_code ignored;  // a stale table would be taken for this fit's
    std::filesystem::remove(path("gyro-check.csv"), ignored);
  }
  std::vector<MotionRecord> grid;
  if (output.step_s) {
    grid = session_motion_on_grid(session, fit, *output.step_s, fit_options.config.integrator);
    write_motion_csv(path("motion-grid.csv"), grid, false);
  }
  if (!output.aem_path.empty())
    write_aem(output.aem_path, aem_export(output.step_s ? grid : motion, output.aem_frame, session.tle()));
  return report;
}

}  // namespace magrec
