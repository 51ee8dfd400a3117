// INTERIM bridge from the Python module to the fit pipeline (issue 15, part 2).
//
// The pipeline (checks of the session, options, the initial file, reconstruct(), the report's
// context) lives today in apps/magrec/cmd_fit.cpp (run_fit), where no other program can call it;
// it is being moved into the library (a Session and pipeline API under include/magrec/). Until
// then this file repeats, step for step and message for message, what run_fit does before and
// after reconstruct(), so that a fit through Python gives the CLI's report.json byte for byte
// (python/tests/test_fit_example.py) and the CLI's errors (test_session_errors.py). Switch both
// functions to the library's API when it lands and delete the copies here.
#include "session_bridge.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "magrec/core/error.hpp"
#include "magrec/estimate/report_json.hpp"

namespace magrec::python {

namespace {

// run_fit's check_field_units: a magnitude ratio to IGRF's of ~1e-9, 1e-5 or 1e-3 is a unit error.
void bridge_check_field_units(const MeasurementSeries& m, const SessionEnvironment& env, const std::vector<double>& t_s) {
  std::vector<double> measured, model;
  for (std::size_t n = 0; n < t_s.size(); ++n) {
    Eigen::Vector3d r, h;
    env.evaluate(t_s[n], r, h);
    measured.push_back(m.h_device_nT.col(static_cast<Eigen::Index>(n)).norm());
    model.push_back(h.norm());
  }
  const auto median = [](std::vector<double> v) {
    std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
    return v[v.size() / 2];
  };
  const double ratio = median(measured) / median(model);
  if (ratio > 0.1 && ratio < 10.0) return;
  std::string guess;
  if (ratio > 3e-10 && ratio < 3e-9) guess = " — the values look like tesla; give nT";
  else if (ratio > 3e-6 && ratio < 3e-5) guess = " — the values look like gauss; give nT (1 G = 1e5 nT)";
  else if (ratio > 3e-4 && ratio < 3e-3) guess = " — the values look like microtesla; give nT (1 uT = 1000 nT)";
  else if (ratio > 3e-3 && ratio < 3e-2) guess = " — the values look like milligauss; give nT (1 mG = 100 nT)";
  else if (ratio > 300 && ratio < 3000) guess = " — the values look like picotesla; give nT";
  throw InputError(InputLocation{m.source, 0, "h1,h2,h3"},
                   fmt::format("the measured field magnitude (median {:.4g}) is {:.3g} times IGRF's along the orbit "
                               "(median {:.0f} nT){}",
                               median(measured), ratio, median(model), guess));
}

// run_fit's check_absurd_values.
void bridge_check_absurd_values(const MeasurementSeries& m, const std::vector<int>& lines, const std::string& file,
                                std::size_t first_row) {
  constexpr double kAbsurd_nT = 1e8;
  for (Eigen::Index k = 0; k < m.h_device_nT.cols(); ++k) {
    const double peak = m.h_device_nT.col(k).cwiseAbs().maxCoeff();
    if (peak > kAbsurd_nT) {
      const std::size_t row = first_row + static_cast<std::size_t>(k);
      throw InputError(InputLocation{file, lines.empty() ? 0 : lines[row], "h1,h2,h3"},
                       fmt::format("a component of {:.4g} nT is beyond any magnetometer's range (|h| > {:.0e} nT): "
                                   "a corrupted row; remove it or fix its value",
                                   peak, kAbsurd_nT));
    }
  }
}

// run_fit's propagate_initial_state: an --initial state at `from` carried forward to `to`.
RotationalState bridge_propagate_initial_state(const UtcInstant& from, const UtcInstant& to, const InitialGuess& guess,
                                               const CheckedSession& s, const std::string& source) {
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
  const FitConfig& config = s.inputs.config;
  SessionEnvironmentOptions env_options;
  env_options.dut1_s = config.dut1_s;
  auto environment = std::make_shared<SessionEnvironment>(Sgp4(s.tle, config.gravity, config.opsmode),
                                                          s.field ? *s.field : IgrfModel::igrf14(), from, dt_s,
                                                          env_options);
  const MeasurementModel carry(environment, {0.0, dt_s}, config.integrator);
  return carry.propagate(guess.state, guess.parameters).back();
}

}  // namespace

CheckedSession check_session(SessionInputs inputs) {
  CheckedSession s;
  s.inputs = std::move(inputs);
  const MeasurementSeries& all = s.inputs.all;
  const FitConfig& config = s.inputs.config;
  const std::string& file = all.source;
  for (const std::string& w : all.warnings) s.warnings.push_back(w);
  s.range = select_interval(all.time, config.from ? &*config.from : nullptr, config.to ? &*config.to : nullptr);
  MeasurementSeries& m = s.selected;
  m.source = all.source;
  m.time.assign(all.time.begin() + static_cast<std::ptrdiff_t>(s.range.begin),
                all.time.begin() + static_cast<std::ptrdiff_t>(s.range.end));
  m.h_device_nT = all.h_device_nT.middleCols(static_cast<Eigen::Index>(s.range.begin),
                                             static_cast<Eigen::Index>(s.range.end - s.range.begin));
  if (m.size() < 2)
    throw InputError(InputLocation{file, 0, "--from/--to"}, fmt::format("only {} measurements in the interval", m.size()));
  for (std::size_t k = 1; k < m.size(); ++k) {
    const double gap_s = m.time[k].seconds_since(m.time[k - 1]);
    if (gap_s > 86400.0) {
      const std::size_t row = s.range.begin + k;
      throw InputError(InputLocation{file, all.line.empty() ? 0 : all.line[row], "time"},
                       fmt::format("the times jump by {:.1f} days (a gap of {} to {}): a clock jump, or two sessions "
                                   "in one file; fit them separately with --from/--to",
                                   gap_s / 86400.0, m.time[k - 1].iso8601(3), m.time[k].iso8601(3)));
    }
  }
  const UtcInstant t1 = m.time.front();
  for (const UtcInstant& t : m.time) s.t_s.push_back(t.seconds_since(t1));

  if (s.inputs.read_tle_source) s.inputs.sets = read_tle_file(s.inputs.tle_source);
  s.tle = nearest_tle(s.inputs.sets, t1.plus_seconds(0.5 * s.t_s.back()));
  s.tle_age_days = std::abs(t1.plus_seconds(0.5 * s.t_s.back()).seconds_since(s.tle.epoch)) / 86400.0;
  if (s.tle_age_days > 30.0)
    throw InputError(InputLocation{s.inputs.tle_source, s.tle.line_number, "epoch"},
                     fmt::format("the nearest element set (epoch {}) is {:.1f} days from the session; SGP4 is not "
                                 "meaningful that far (get elements within a few days)",
                                 s.tle.epoch.iso8601(3), s.tle_age_days));
  if (s.tle_age_days > 3.0)
    s.warnings.push_back(fmt::format("TLE epoch {} is {:.1f} days from the middle of the session (more than 3 days)",
                                     s.tle.epoch.iso8601(0), s.tle_age_days));
  if (!config.igrf_coefficients.empty())
    s.field = std::make_shared<const IgrfModel>(IgrfModel::from_file(config.igrf_coefficients));
  SessionEnvironmentOptions env_options;
  env_options.dut1_s = config.dut1_s;
  auto environment = std::make_shared<SessionEnvironment>(Sgp4(s.tle, config.gravity, config.opsmode),
                                                          s.field ? *s.field : IgrfModel::igrf14(), t1,
                                                          std::max(s.t_s.back(), 1.0), env_options);
  bridge_check_field_units(m, *environment, s.t_s);
  bridge_check_absurd_values(m, all.line, file, s.range.begin);
  s.environment = std::move(environment);
  return s;
}

std::shared_ptr<FitOutcome> fit_session(const CheckedSession& s, const FitRequest& a) {
  FitConfig config = s.inputs.config;
  FitOptions& options = config.options;
  if (a.max_iterations) options.max_iterations = *a.max_iterations;
  if (a.threads) options.threads = *a.threads;
  if (a.seed) options.seed = *a.seed;
  if (!a.fix.empty())
    for (const auto& [name, value] : FixedParameters::parse(a.fix).by_name) options.fixed.by_name[name] = value;
  options.fixed.mask();
  if (a.robust) options.robust_loss = parse_robust_loss(*a.robust, InputLocation{"", 0, "--robust"});
  if (a.robust_scale_nT) options.robust_scale_nT = *a.robust_scale_nT;
  if (options.robust_loss != RobustLoss::kNone && options.robust_scale_nT < 0)
    throw InputError(InputLocation{"", 0, "--robust-scale"}, "must be > 0 nT (omit it for the automatic scale)");
  if (a.calibration) config.calibration = parse_calibration_choice(*a.calibration, InputLocation{"", 0, "--calibration"});
  if (a.bias_drift) options.bias_drift = true;

  const UtcInstant t1 = s.selected.time.front();
  std::optional<InitialGuess> start;
  ReconstructOptions reconstruct_options;
  if (a.initial_text) {
    const InitialValues init = parse_initial_json(*a.initial_text, a.initial_source);
    InitialGuess guess = init.guess;
    if (!inertia_ratios_physical(guess.parameters.lambda, guess.parameters.mu))
      throw InputError(InputLocation{a.initial_source, 0, "parameters.lambda"},
                       fmt::format("lambda = {}, mu = {} are not physical inertia ratios (I1 = lambda, I2 = 1 + "
                                   "lambda mu, I3 = 1 must be positive and obey the triangle inequalities)",
                                   guess.parameters.lambda, guess.parameters.mu));
    if (!init.has_initial_state)
      throw InputError(InputLocation{a.initial_source, 0, "initial_state"},
                       "needs omega_rad_s and quaternion to start a fit from it (or omit --initial for the global search)");
    if (init.t1 && std::abs(init.t1->seconds_since(t1)) > 1e-3)
      guess.state = bridge_propagate_initial_state(*init.t1, t1, guess, s, a.initial_source);
    start = guess;
  } else {
    reconstruct_options.search.threads = options.threads;
    reconstruct_options.search.seed = options.seed;
  }
  reconstruct_options.fit = options;
  reconstruct_options.calibration = config.calibration;
  if (a.search_budget_s) reconstruct_options.search_budget_s = *a.search_budget_s;
  if (a.search_rounds) reconstruct_options.max_search_rounds = *a.search_rounds;
  reconstruct_options.screen_outliers = !a.keep_outliers;

  auto out = std::make_shared<FitOutcome>();
  out->field = s.field;
  out->environment = s.environment;
  out->integrator = config.integrator;
  out->tle = s.tle;
  out->reconstruction =
      reconstruct(s.environment, s.t_s, s.selected.h_device_nT, config.integrator, start, reconstruct_options);
  const Reconstruction& rec = out->reconstruction;
  std::vector<RejectedRecord> rejected;
  for (const RejectedSample& r : rec.rejected) {
    const std::size_t row = s.range.begin + r.index;
    rejected.push_back({s.selected.time[r.index], s.inputs.all.line.empty() ? 0 : s.inputs.all.line[row], r.reason});
  }
  ReportContext context;
  context.tle = &out->tle;
  context.extra_warnings = s.warnings;
  context.extra["diagnostics"] = diagnostics_to_json(rec.diagnostics, rejected);
  if (rec.rounds.empty()) {
    context.extra["search"] = nullptr;
  } else {
    nlohmann::json rounds = nlohmann::json::array();
    for (const SearchRound& sr : rec.rounds)
      rounds.push_back({{"round", sr.round},
                        {"seed", sr.seed},
                        {"schedule", sr.schedule},
                        {"sigma_nT", sr.sigma_nT},
                        {"verdict", sr.suspect ? "suspect" : "good"}});
    context.extra["search"] = {
        {"budget_s", a.search_budget_s ? nlohmann::json(*a.search_budget_s) : nlohmann::json("automatic")},
        {"rounds", rounds}};
  }
  out->report_json = report_to_json(rec.fit, context).dump(1) + "\n";
  out->motion = reconstruct_motion(*s.environment, *rec.model, rec.fit);
  return out;
}

}  // namespace magrec::python
