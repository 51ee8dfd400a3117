// `magrec fit`: reconstruct the motion of one session — read the TLE and the measurements, find
// the global minimum of the seed's functional (or start from --initial), fit, and write
// report.json, motion.csv, the figures and optionally a CCSDS AEM.
#include <algorithm>
#include <cmath>
#include <filesystem>

#include <unistd.h>

#include <fmt/format.h>

#include "command.hpp"
#include "magrec/core/atomic_file.hpp"
#include "magrec/core/error.hpp"
#include "magrec/environment/field_scale.hpp"
#include "magrec/environment/session_environment.hpp"
#include "magrec/estimate/fit.hpp"
#include "magrec/estimate/global_search.hpp"
#include "magrec/estimate/report_json.hpp"
#include "magrec/io/aem.hpp"
#include "magrec/io/fit_config.hpp"
#include "magrec/io/measurements_csv.hpp"
#include "magrec/io/motion_csv.hpp"
#include "magrec/io/output_paths.hpp"
#include "magrec/io/plot_runner.hpp"
#include "magrec/orbit/tle.hpp"

namespace magrec::cli {
namespace {

struct FitArgs {
  std::string tle, measurements, config, initial, out = "magrec-out", fix, from, to, robust, aem;
  std::string columns, units, time_format, name;  // measurements dialect; TLE object name
  std::optional<long> norad;
  bool skip_bad_rows = false;
  std::optional<int> max_iterations, threads;
  std::optional<std::uint64_t> seed;
  std::optional<double> robust_scale_nT;
  bool no_plot = false;
};

void info(const std::string& text) {
  if (!global_options().quiet) fmt::print("{}", text);
}

void warn(std::vector<std::string>& warnings, const std::string& text) {
  warnings.push_back(text);
  if (!global_options().quiet) fmt::print(stderr, "magrec: warning: {}\n", text);
}

// The measured magnitude against IGRF's: a factor of ~1e-9, 1e-5 or 1e-3 is a unit error.
void check_field_units(const MeasurementSeries& m, const SessionEnvironment& env, const std::vector<double>& t_s) {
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

// The state of an --initial file given at `from` (before the first measurement `to`, e.g. the
// report of an earlier part of the session), carried forward with its own parameters. Backwards
// is refused: the integrator runs forward only, and a report's motion.csv already holds the
// states inside its own interval.
RotationalState propagate_initial_state(const UtcInstant& from, const UtcInstant& to, const InitialGuess& guess,
                                        const Tle& tle, const IgrfModel& field, const FitConfig& config,
                                        const std::string& source) {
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
  auto environment = std::make_shared<SessionEnvironment>(Sgp4(tle, config.gravity, config.opsmode), field, from,
                                                          dt_s, env_options);
  const MeasurementModel carry(environment, {0.0, dt_s}, config.integrator);
  return carry.propagate(guess.state, guess.parameters).back();
}

void print_summary(const FitResult& r) {
  if (global_options().quiet) return;
  fmt::print("\n  N = {}   t1 = {}   span = {:.1f} min   sigma = {:.1f} nT   {} after {} iterations\n", r.N,
             r.t1.iso8601(3), r.tN.seconds_since(r.t1) / 60.0, r.sigma_nT, r.converged ? "converged" : "NOT CONVERGED",
             r.iterations);
  fmt::print("  {:<8} {:>16} {:>14}  {}\n", "param", "value", "sigma", "unit");
  const auto row = [](const std::string& name, int i, const FitResult& res) {
    const double v = res.value[static_cast<std::size_t>(i)], s = res.sigma[static_cast<std::size_t>(i)];
    const bool is_free = res.free[static_cast<std::size_t>(i)];
    fmt::print("  {:<8} {:>16.6g} {:>14}  {}\n", name, v, is_free && std::isfinite(s) ? fmt::format("{:.3g}", s) : is_free ? "undetermined" : "fixed",
               fit_parameter_units()[static_cast<std::size_t>(i)]);
  };
  for (int i : report_parameter_indices()) row(fit_parameter_names()[static_cast<std::size_t>(i)], i, r);
  const Eigen::Vector3d w = r.initial_state.omega_body_rad_s * kDegPerRad;
  fmt::print("  omega(t1) = ({:.4f}, {:.4f}, {:.4f}) deg/s   bias = ({:.1f}, {:.1f}, {:.1f}) nT\n", w[0], w[1], w[2],
             r.bias_nT[0], r.bias_nT[1], r.bias_nT[2]);
  for (const std::string& w_text : r.warnings) fmt::print("  warning: {}\n", w_text);
}

void run_fit(const FitArgs& a) {
  FitConfig config = a.config.empty() ? FitConfig{} : read_fit_config(a.config);
  FitOptions& options = config.options;
  if (a.max_iterations) options.max_iterations = *a.max_iterations;
  if (a.threads) options.threads = *a.threads;
  if (a.seed) options.seed = *a.seed;
  if (!a.fix.empty()) {  // the command line replaces the file's list
    FixedParameters from_cli = FixedParameters::parse(a.fix);
    options.fixed.by_name.swap(from_cli.by_name);
  }
  options.fixed.mask();
  check_fixed_values(options.fixed, a.fix.empty() ? a.config + " [fit.fix]" : "--fix");
  if (a.initial.empty()) require_fixed_values(options.fixed, a.fix.empty() ? a.config + " [fit.fix]" : "--fix");
  if (!a.robust.empty()) options.robust_loss = parse_robust_loss(a.robust, InputLocation{"", 0, "--robust"});
  if (a.robust_scale_nT) options.robust_scale_nT = *a.robust_scale_nT;
  if (a.robust_scale_nT && options.robust_loss == RobustLoss::kNone)
    throw InputError(InputLocation{"", 0, "--robust-scale"}, "has no effect without a robust loss: add --robust huber or --robust cauchy");
  if (options.robust_loss != RobustLoss::kNone && !(options.robust_scale_nT > 0))
    throw InputError(InputLocation{"", 0, "--robust-scale"}, "a robust loss needs a scale in nT > 0");
  if (!a.from.empty()) config.from = parse_utc_option(a.from, "--from");
  if (!a.to.empty()) config.to = parse_utc_option(a.to, "--to");
  MeasurementsReadOptions& read_options = config.input;
  if (!a.columns.empty()) {
    read_options.columns = parse_column_map(a.columns, "--columns");
    read_options.columns_source = "--columns";
  }
  if (!a.units.empty()) {
    read_options.unit = a.units;
    read_options.unit_source = "--units";
  }
  if (!a.time_format.empty()) read_options.time_format = parse_time_format(a.time_format, "--time-format");
  if (a.skip_bad_rows) read_options.skip_bad_rows = true;
  if (a.norad) config.orbit.norad = a.norad;
  if (!a.name.empty()) config.orbit.name = a.name;
  // Outputs are checked before any work: a bad path is bad input, not a failure after the fit.
  prepare_output_directory(a.out, "--out");
  if (!a.aem.empty()) check_output_file(a.aem, "--aem");
  std::vector<std::string> warnings;

  // Measurements, restricted to [from, to].
  MeasurementSeries all = read_measurements_csv(a.measurements, read_options);
  for (const std::string& w : all.warnings) warn(warnings, w);
  const IndexRange range = select_interval(all.time, config.from ? &*config.from : nullptr, config.to ? &*config.to : nullptr);
  MeasurementSeries m;
  m.source = all.source;
  m.time.assign(all.time.begin() + static_cast<std::ptrdiff_t>(range.begin), all.time.begin() + static_cast<std::ptrdiff_t>(range.end));
  m.h_device_nT = all.h_device_nT.middleCols(static_cast<Eigen::Index>(range.begin), static_cast<Eigen::Index>(range.end - range.begin));
  {
    const std::array<bool, kNumFitParameters> fixed = options.fixed.mask();
    check_enough_measurements(all, m.size(), config.from.has_value() || config.to.has_value(),
                              static_cast<int>(std::count(fixed.begin(), fixed.end(), false)));
  }
  // A gap of days inside one session is a clock jump, not telemetry: refuse it before it is
  // mistaken for an orbit problem.
  for (std::size_t k = 1; k < m.size(); ++k) {
    const double gap_s = m.time[k].seconds_since(m.time[k - 1]);
    if (gap_s > 86400.0) {
      const std::size_t row = range.begin + k;
      throw InputError(InputLocation{a.measurements, all.line.empty() ? 0 : all.line[row], "time"},
                       fmt::format("the times jump by {:.1f} days (a gap of {} to {}): a clock jump, or two sessions "
                                   "in one file; fit them separately with --from/--to",
                                   gap_s / 86400.0, m.time[k - 1].iso8601(3), m.time[k].iso8601(3)));
    }
  }
  const UtcInstant t1 = m.time.front();
  std::vector<double> t_s;
  for (const UtcInstant& t : m.time) t_s.push_back(t.seconds_since(t1));

  // The orbit: the element set nearest the middle of the session.
  const std::vector<Tle> sets = select_tle_object(read_tle_file(a.tle), config.orbit, a.tle);
  const Tle& tle = nearest_tle(sets, t1.plus_seconds(0.5 * t_s.back()));
  const double age_days = std::abs(t1.plus_seconds(0.5 * t_s.back()).seconds_since(tle.epoch)) / 86400.0;
  if (age_days > 30.0)
    throw InputError(InputLocation{a.tle, tle.line_number, "epoch"},
                     fmt::format("the nearest element set (epoch {}) is {:.1f} days from the session; SGP4 is not "
                                 "meaningful that far (get elements within a few days)",
                                 tle.epoch.iso8601(3), age_days));
  if (age_days > 3.0)
    warn(warnings, fmt::format("TLE epoch {} is {:.1f} days from the middle of the session (more than 3 days)",
                               tle.epoch.iso8601(0), age_days));
  const IgrfModel field_owned =
      config.igrf_coefficients.empty() ? IgrfModel{} : IgrfModel::from_file(config.igrf_coefficients);
  const IgrfModel& field = config.igrf_coefficients.empty() ? IgrfModel::igrf14() : field_owned;
  for (const std::size_t k : {std::size_t{0}, m.size() - 1})
    field.check_date(m.time[k].decimal_year(),
                     InputLocation{a.measurements, all.line.empty() ? 0 : all.line[range.begin + k], "time"},
                     fmt::format("the measurement time {}", m.time[k].iso8601(3)));
  SessionEnvironmentOptions env_options;
  env_options.dut1_s = config.dut1_s;
  auto environment = std::make_shared<SessionEnvironment>(Sgp4(tle, config.gravity, config.opsmode), field, t1,
                                                          std::max(t_s.back(), 1.0), env_options);
  check_field_units(m, *environment, t_s);
  if (const auto w = field_scale_warning(measure_field_scale(m.h_device_nT, *environment, t_s), a.measurements)) warn(warnings, *w);
  info(fmt::format("magrec fit: {} measurements over {:.1f} min from {}; TLE {} (epoch {}, {:.2f} d away)\n", m.size(),
                   t_s.back() / 60.0, t1.iso8601(3), tle.name.empty() ? tle.catalog_number : tle.name,
                   tle.epoch.iso8601(0), age_days));

  const MeasurementModel model(environment, t_s, config.integrator);
  InitialGuess guess;
  if (!a.initial.empty()) {
    const InitialValues init = read_initial_json(a.initial);
    guess = init.guess;
    if (!inertia_ratios_physical(guess.parameters.lambda, guess.parameters.mu))
      throw InputError(InputLocation{a.initial, 0, "parameters.lambda"},
                       fmt::format("lambda = {}, mu = {} are not physical inertia ratios (I1 = lambda, I2 = 1 + "
                                   "lambda mu, I3 = 1 must be positive and obey the triangle inequalities)",
                                   guess.parameters.lambda, guess.parameters.mu));
    check_fixed_with_initial(options.fixed, guess.parameters, a.fix.empty() ? a.config + " [fit.fix]" : "--fix");
    if (!init.has_initial_state)
      throw InputError(InputLocation{a.initial, 0, "initial_state"},
                       "needs omega_rad_s and quaternion to start a fit from it (or omit --initial for the global search)");
    if (init.t1 && std::abs(init.t1->seconds_since(t1)) > 1e-3) {
      guess.state = propagate_initial_state(*init.t1, t1, guess, tle, field, config, a.initial);
      info(fmt::format("  initial state propagated from {} to the first measurement {} ({:.1f} s)\n",
                       init.t1->iso8601(3), t1.iso8601(3), t1.seconds_since(*init.t1)));
    }
  } else {
    GlobalSearchOptions search;
    search.fit = options;
    search.threads = options.threads;
    search.seed = options.seed;
    if (!global_options().quiet) {
      // On a terminal one line is rewritten in place; in a log, one line per stage.
      const bool terminal = isatty(STDERR_FILENO) != 0;
      search.progress = [terminal, last = std::string()](const std::string& stage, double fraction) mutable {
        if (terminal) {
          fmt::print(stderr, "\r  global search: {:<44} {:5.1f} %", stage, 100.0 * fraction);
          if (fraction >= 1.0) fmt::print(stderr, "\n");
        } else if (stage != last) {
          fmt::print(stderr, "  global search: {} ({:.0f} %)\n", stage, 100.0 * fraction);
        }
        last = stage;
      };
    }
    guess = global_search(*environment, t_s, m.h_device_nT, measurement_model_factory(environment, config.integrator), search).guess;
  }
  const FitResult result = fit(model, m.h_device_nT, guess, options);

  // Outputs.
  prepare_output_directory(a.out, "--out");
  const auto out = [&](const char* name) { return (std::filesystem::path(a.out) / name).string(); };
  ReportContext context;
  context.tle = &tle;
  context.extra_warnings = warnings;
  write_report_json(out("report.json"), result, context);
  const std::vector<MotionRecord> motion = reconstruct_motion(*environment, model, result);
  write_file_atomically(out("motion.csv"), format_motion_csv(motion));
  if (!a.aem.empty()) {
    AemExport aem;
    aem.object_name = tle.name.empty() ? tle.catalog_number : tle.name;
    aem.object_id = aem_object_id_from_tle(tle.international_designator);
    for (const MotionRecord& r : motion) {
      aem.time.push_back(r.time);
      aem.q_body_to_teme.push_back(r.q_body_to_teme);
      aem.omega_body_rad_s.push_back(r.omega_body_rad_s);
    }
    write_aem(a.aem, aem);
  }
  print_summary(result);
  if (a.no_plot) remove_stale_figures(a.out);
  if (!a.no_plot) {
    std::string message;
    if (render_figures(a.out, &message)) info(fmt::format("  figures: {}/fit.png, fit.pdf, correlation.png\n", a.out));
    else fmt::print(stderr, "magrec: note: {}\n", message);
  }
  info(fmt::format("  wrote {}/report.json and motion.csv\n", a.out));
  if (!result.converged)
    throw FitNotConverged(fmt::format("the fit did not converge ({}); results written with \"converged\": false",
                                      result.termination));
}

void setup_fit(CLI::App& app) {
  auto a = std::make_shared<FitArgs>();
  CLI::App* cmd = app.add_subcommand("fit", "Reconstruct the rotation of one session and estimate its parameters with sigmas");
  cmd->add_option("--tle", a->tle, "TLE file (2- or 3-line sets; the set nearest the session's middle is used)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--norad", a->norad, "Catalogue number of the satellite in a multi-object TLE file")->check(CLI::Range(1L, 999999999L));
  cmd->add_option("--name", a->name, "Name (or part of it) of the satellite in a multi-object TLE file");
  cmd->add_option("--measurements", a->measurements, "Measurements CSV: time,h1,h2,h3 or columns mapped by --columns (UTC; nT unless --units; device frame)")->required()->check(CLI::ExistingFile);
  cmd->add_option("--columns", a->columns, "Columns of the measurements file: 'time=utc,h1=mag_x,h2=mag_y,h3=mag_z'");
  cmd->add_option("--units", a->units, "Unit of h1..h3 in the measurements file: nT, uT, mG, G, T");
  cmd->add_option("--time-format", a->time_format, "Times of the measurements file: iso (extended, basic, year-day) or unix (seconds)");
  cmd->add_flag("--skip-bad-rows", a->skip_bad_rows, "Drop unreadable rows of the measurements file (counted in a warning)");
  cmd->add_option("--config", a->config, "FIT.toml with the options below and more (docs/cli.md)")->check(CLI::ExistingFile);
  cmd->add_option("--initial", a->initial, "Start from a report.json or truth.json instead of the global search")->check(CLI::ExistingFile);
  cmd->add_option("--out", a->out, "Output directory")->capture_default_str();
  cmd->add_option("--fix", a->fix, "Hold parameters fixed: 'lambda=1.2,alpha=0', or bare names at the --initial file's value");
  cmd->add_option("--from", a->from, "Use measurements from this UTC time on");
  cmd->add_option("--to", a->to, "Use measurements up to this UTC time");
  cmd->add_option("--max-iterations", a->max_iterations, "Trust-region iterations (0: evaluate at the initial values)");
  cmd->add_option("--threads", a->threads, "Worker threads of the global search")->check(CLI::Range(1, 256));
  cmd->add_option("--seed", a->seed, "Seed of the global search's choices (results are reproducible)");
  cmd->add_option("--robust", a->robust, "Robust loss for outliers: none, huber, cauchy")->check(CLI::IsMember({"none", "huber", "cauchy"}));
  cmd->add_option("--robust-scale", a->robust_scale_nT, "Scale of the robust loss [nT]");
  cmd->add_option("--aem", a->aem, "Also write the attitude as a CCSDS AEM 2.0 file");
  cmd->add_flag("--no-plot", a->no_plot, "Do not draw fit.png / fit.pdf / correlation.png");
  cmd->footer(
      "Examples:\n"
      "  magrec fit --tle sat.tle --measurements session.csv --out result\n"
      "  magrec fit --tle sat.tle --measurements session.csv --initial result/report.json --fix lambda,mu\n"
      "Exit codes: 0 converged, 1 not converged (results still written), 2 bad input, 3 internal error.");
  cmd->callback([a] { run_fit(*a); });
}

}  // namespace

MAGREC_COMMAND(40, setup_fit);

}  // namespace magrec::cli
