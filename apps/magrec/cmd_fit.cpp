// `magrec fit`: reconstruct the motion of one session. A thin client of the library's pipeline
// (pipeline/session.hpp, pipeline/session_fit.hpp): the options parsed and merged with FIT.toml,
// the session built and fitted there, the summary printed and the figures drawn here.
#include <algorithm>
#include <cmath>
#include <filesystem>
#include <optional>

#include <unistd.h>

#include <fmt/format.h>

#include "command.hpp"
#include "magrec/core/error.hpp"
#include "magrec/io/fit_config.hpp"
#include "magrec/io/output_paths.hpp"
#include "magrec/io/plot_runner.hpp"
#include "magrec/pipeline/session_fit.hpp"

namespace magrec::cli {
namespace {

struct FitArgs {
  std::string tle, measurements, config, initial, out = "magrec-out", fix, from, to, robust, aem, frame = "TEME",
                                                  calibration;
  std::string columns, units, time_format, name;  // measurements dialect; TLE object name
  std::optional<std::string> bias_regressors;
  std::string bias_eclipse_relax;
  std::string inertia_kg_m2;                                     // I1 or I1,I2,I3
  std::vector<std::string> priors;                               // --prior, each NAME=VALUE:SIGMA[,...]
  std::string gyro, gyro_columns, gyro_units, gyro_time_format;  // the gyro check's file and dialect
  std::optional<long> norad;
  bool skip_bad_rows = false;
  std::optional<int> max_iterations, threads, torque_axis;
  std::optional<double> step_s;
  std::optional<std::uint64_t> seed;
  std::optional<double> robust_scale_nT, search_budget_s;
  std::optional<int> search_rounds;
  bool no_plot = false, keep_outliers = false, bias_drift = false, bias_eclipse = false, time_offset = false,
       use_gyro = false, torque_rate = false;
  double gyro_sigma_deg_s = 0.0;  // --gyro-sigma; 0: not given
};

void info(const std::string& text) {
  if (!global_options().quiet) fmt::print("{}", text);
}

void print_diagnostics(const Reconstruction& rec, const std::vector<RejectedRecord>& rejected) {
  if (global_options().quiet) return;
  const FitDiagnostics& d = rec.diagnostics;
  fmt::print(
      "  residual RMS = ({:.1f}, {:.1f}, {:.1f}) nT   noise from the data = {:.1f} nT   ratio = {:.2f}   "
      "lag-1 = ({:.2f}, {:.2f}, {:.2f})\n",
      d.residual_rms_nT[0], d.residual_rms_nT[1], d.residual_rms_nT[2], d.noise.value_nT, d.sigma_ratio,
      d.lag1_autocorrelation[0], d.lag1_autocorrelation[1], d.lag1_autocorrelation[2]);
  if (!rejected.empty()) {
    fmt::print("  {} samples rejected as outliers (listed in report.json):\n", rejected.size());
    for (std::size_t k = 0; k < rejected.size() && k < 5; ++k)
      fmt::print("    {} (line {}): {}\n", rejected[k].time.iso8601(3), rejected[k].line, rejected[k].reason);
    if (rejected.size() > 5) fmt::print("    ... and {} more\n", rejected.size() - 5);
  }
  if (rec.rounds.size() > 1)
    fmt::print("  global search: {} rounds ({:.0f} s budget), the best kept\n", rec.rounds.size(), rec.search_budget_s);
  if (d.suspect) fmt::print("  verdict: SUSPECT: {}\n", d.reason);
  else fmt::print("  verdict: good: {}\n", d.reason);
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
    fmt::print("  {:<8} {:>16.6g} {:>14}  {}\n", name, v,
               is_free && std::isfinite(s) ? fmt::format("{:.3g}", s)
               : is_free                   ? "undetermined"
                                           : "fixed",
               fit_parameter_units()[static_cast<std::size_t>(i)]);
  };
  for (int i : report_parameter_indices()) row(fit_parameter_names()[static_cast<std::size_t>(i)], i, r);
  if (r.parameters.torque_axis != 0) {
    row("epsilon", kEpsilon, r);
    const double s = r.sigma[kEpsilon];
    fmt::print(
        "  constant torque about axis {}: epsilon = {:.4g} deg/s^2{} (torque = epsilon I{} [N m] with I{} in kg m^2)\n",
        r.parameters.torque_axis, r.value[kEpsilon] * kDegPerRad,
        r.free[kEpsilon] && std::isfinite(s) ? fmt::format(" +- {:.2g}", s * kDegPerRad) : "", r.parameters.torque_axis,
        r.parameters.torque_axis);
    if (r.free[kEpsilonRate] || r.value[kEpsilonRate] != 0.0) {
      row("eps_rate", kEpsilonRate, r);
      const double sr = r.sigma[kEpsilonRate];
      fmt::print(
          "  torque ramp: epsilon(t) = epsilon + epsilon_rate t, epsilon_rate = {:.4g} deg/s^3{} (t in s since t1)\n",
          r.value[kEpsilonRate] * kDegPerRad,
          r.free[kEpsilonRate] && std::isfinite(sr) ? fmt::format(" +- {:.2g}", sr * kDegPerRad) : "");
    }
  }
  const Eigen::Vector3d w = r.initial_state.omega_body_rad_s * kDegPerRad;
  fmt::print("  omega(t1) = ({:.4f}, {:.4f}, {:.4f}) deg/s   bias = ({:.1f}, {:.1f}, {:.1f}) nT\n", w[0], w[1], w[2],
             r.bias_nT[0], r.bias_nT[1], r.bias_nT[2]);
  for (const std::string& w_text : r.warnings) fmt::print("  warning: {}\n", w_text);
}

// The SI lines of the summary (with --inertia-kg-m2).
void print_physical(const FitResult& r, const std::optional<InertiaInput>& inertia) {
  if (!inertia || global_options().quiet) return;
  std::string line;
  for (const PhysicalQuantity& q : physical_quantities(r, *inertia)) {
    const std::string value = q.given                  ? fmt::format("{:.5g} {} (given)", q.value, q.unit)
                              : std::isfinite(q.sigma) ? fmt::format("{:.5g} +- {:.2g} {}", q.value, q.sigma, q.unit)
                                                       : fmt::format("{:.5g} {} (undetermined)", q.value, q.unit);
    line += fmt::format("{}{} = {}", line.empty() ? "" : ",  ", q.name, value);
  }
  fmt::print("  in SI ({}): {}\n", inertia->source, line);
}

// The calibration lines of the summary: S with its sigmas, the drift, and why this mode.
void print_calibration(const FitResult& r) {
  if (global_options().quiet) return;
  const CalibrationResult& c = r.calibration;
  fmt::print("  calibration: {} ({})\n", calibration_name(c.mode), c.chosen_by.empty() ? "-" : c.chosen_by);
  if (!c.constraint.empty()) fmt::print("    {}\n", c.constraint);
  if (c.mode != Calibration::kNone) {
    for (int i = 0; i < 3; ++i) {
      std::string row;
      for (int j = 0; j < 3; ++j) {
        const double s = c.matrix_sigma(i, j);
        row +=
            fmt::format("  {:>9.6f} +- {:<9}", c.matrix(i, j), std::isfinite(s) ? fmt::format("{:.2g}", s) : "fixed");
      }
      fmt::print("    S{} [1]{}\n", i + 1, row);
    }
  }
  if (c.bias_drift)
    fmt::print("    bias drift = ({:.4g} +- {:.2g}, {:.4g} +- {:.2g}, {:.4g} +- {:.2g}) nT/s\n", c.drift_nT_s[0],
               c.drift_sigma_nT_s[0], c.drift_nT_s[1], c.drift_sigma_nT_s[1], c.drift_nT_s[2], c.drift_sigma_nT_s[2]);
  const auto first = static_cast<Eigen::Index>(c.terms.size() - 3 * c.regressors.size());
  for (std::size_t k = 0; k < c.regressors.size(); ++k) {
    const Eigen::Index at = first + 3 * static_cast<Eigen::Index>(k);
    fmt::print("    bias per {} [nT per {}] = ({:.4g} +- {:.2g}, {:.4g} +- {:.2g}, {:.4g} +- {:.2g})\n",
               c.regressors[k].first, c.regressors[k].second, c.value[at], c.sigma[at], c.value[at + 1],
               c.sigma[at + 1], c.value[at + 2], c.sigma[at + 2]);
  }
}

// The priors' lines of the summary: each parameter with the prior's, the posterior's and the
// data's own σ, and the agreement test.
void print_priors(const FitResult& r) {
  if (r.prior.empty() || global_options().quiet) return;
  const PriorSummary& p = r.prior;
  fmt::print("  priors (weighed with sigma {:.1f} nT; agreement chi2 = {:.3g} for {} dof, p = {:.3g}):\n", p.noise_nT,
             p.agreement_chi2, p.agreement_dof, p.agreement_p_value);
  for (const PriorTerm& t : p.terms) {
    const std::string unit = t.unit == "1" ? "" : " " + t.unit;
    fmt::print("    {} = {:.6g} +- {:.3g}{}   prior {:.6g} +- {:.3g}   data alone +- {}   prior's share {:.0f} %\n",
               t.name, t.value, t.sigma, unit, t.prior_value, t.prior_sigma,
               std::isfinite(t.sigma_data_only) ? fmt::format("{:.3g}", t.sigma_data_only) : "undetermined",
               100.0 * t.prior_share);
  }
}

// The gyro check's line of the summary; its warnings go to standard error (and report.json).
void print_gyro_check(const SessionFit& fit) {
  if (!fit.gyro || global_options().quiet) return;
  const GyroFusionResult& used = fit.reconstruction.fit.gyro;
  if (used.used) {
    const Eigen::Vector3d b = used.bias_rad_s * kDegPerRad, sb = used.bias_sigma_rad_s * kDegPerRad;
    fmt::print(
        "  gyro as data: sigma {:.4g} deg/s ({}), weight {:.4g} nT per deg/s, bias ({:.4f}, {:.4f}, {:.4f}) +- "
        "({:.2g}, {:.2g}, {:.2g}) deg/s\n",
        used.sigma_rad_s * kDegPerRad, used.sigma_estimated ? "estimated" : "given",
        used.weight_nT_per_rad_s / kDegPerRad, b[0], b[1], b[2], sb[0], sb[1], sb[2]);
  }
  const Eigen::Vector3d rms = fit.gyro->rms_rad_s * kDegPerRad, bias = fit.gyro->bias_rad_s * kDegPerRad;
  fmt::print(
      "  gyro check{}: RMS ({:.3g}, {:.3g}, {:.3g}) deg/s after a gyro bias ({:.3f}, {:.3f}, {:.3f}) deg/s, {} "
      "samples\n",
      used.used ? " (not independent: fitted)" : "", rms[0], rms[1], rms[2], bias[0], bias[1], bias[2],
      fit.gyro->times_s.size());
  for (const std::string& w : fit.warnings) fmt::print(stderr, "magrec: warning: {}\n", w);
}

void run_fit(const FitArgs& a) {
  SessionFitOptions fit_options;
  FitConfig& config = fit_options.config;
  if (!a.config.empty()) config = read_fit_config(a.config);
  FitOptions& options = config.options;
  if (a.max_iterations) options.max_iterations = *a.max_iterations;
  if (a.threads) config.threads = *a.threads;
  if (a.seed) config.seed = *a.seed;
  if (!a.fix.empty()) {  // the command line replaces the file's list
    FixedParameters from_cli = FixedParameters::parse(a.fix);
    options.fixed.by_name.swap(from_cli.by_name);
  }
  fit_options.fix_source = a.fix.empty() ? a.config + " [fit.fix]" : "--fix";
  fit_options.initial_path = a.initial;
  fit_options.config_path = a.config;
  if (!a.robust.empty()) options.robust_loss = parse_robust_loss(a.robust, InputLocation{"", 0, "--robust"});
  if (a.robust_scale_nT) options.robust_scale_nT = *a.robust_scale_nT;
  if (!a.calibration.empty())
    config.calibration = parse_calibration_choice(a.calibration, InputLocation{"", 0, "--calibration"});
  if (a.bias_drift) options.bias_drift = true;
  if (a.bias_regressors) config.bias.columns = parse_bias_regressor_columns(*a.bias_regressors, "--bias-regressors");
  if (a.bias_eclipse) config.bias.eclipse = true;
  if (!a.bias_eclipse_relax.empty())
    config.bias.eclipse_relax_s = parse_relaxation_times(a.bias_eclipse_relax, "--bias-eclipse-relax");
  if (a.torque_axis) options.torque_axis = *a.torque_axis;
  if (a.torque_rate) options.torque_rate = true;
  if (a.time_offset) config.estimate_time_offset = true;
  if (!a.priors.empty()) {  // the command line replaces the file's priors
    options.priors.clear();
    for (const std::string& text : a.priors) {
      std::vector<ParameterPrior> more = parse_priors(text, "--prior", options.priors);
      options.priors.insert(options.priors.end(), more.begin(), more.end());
    }
  }
  if (!a.inertia_kg_m2.empty()) config.inertia = parse_inertia_kg_m2(a.inertia_kg_m2, "--inertia-kg-m2");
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
  if (!a.gyro.empty()) config.gyro_file = a.gyro;
  GyroReadOptions& gyro_options = config.gyro;
  if (!a.gyro_columns.empty()) {
    gyro_options.columns = parse_gyro_column_map(a.gyro_columns, "--gyro-columns");
    gyro_options.columns_source = "--gyro-columns";
  }
  if (!a.gyro_units.empty()) {
    if (!rate_unit_to_rad_s(a.gyro_units))
      throw InputError(InputLocation{"", 0, "--gyro-units"},
                       fmt::format("unknown rate unit '{}' (deg/s, rad/s)", a.gyro_units));
    gyro_options.unit = a.gyro_units;
    gyro_options.unit_source = "--gyro-units";
  }
  if (!a.gyro_time_format.empty())
    gyro_options.time_format = parse_time_format(a.gyro_time_format, "--gyro-time-format");
  if (a.skip_bad_rows) gyro_options.skip_bad_rows = true;
  if (a.use_gyro) config.use_gyro = true;
  if (a.gyro_sigma_deg_s != 0.0) config.gyro_sigma_rad_s = a.gyro_sigma_deg_s * kRadPerDeg;  // checked by fit_session
  if (a.norad) config.orbit.norad = a.norad;
  if (!a.name.empty()) config.orbit.name = a.name;
  fit_options.search_budget_s = a.search_budget_s;
  if (a.search_rounds) fit_options.max_search_rounds = *a.search_rounds;
  fit_options.screen_outliers = !a.keep_outliers;
  check_session_fit_options(fit_options);
  // Outputs are checked before any work: a bad path is bad input, not a failure after the fit.
  prepare_output_directory(a.out, "--out");
  if (!a.aem.empty()) check_output_file(a.aem, "--aem");

  const Session session = Session::from_files(a.measurements, a.tle, config);
  for (const std::string& w : session.warnings())
    if (!global_options().quiet) fmt::print(stderr, "magrec: warning: {}\n", w);
  const Tle& tle = session.tle();
  info(fmt::format("magrec fit: {} measurements over {:.1f} min from {}; TLE {} (epoch {}, {:.2f} d away)\n",
                   session.measurements().size(), session.t_s().back() / 60.0, session.t1().iso8601(3),
                   tle.name.empty() ? tle.catalog_number : tle.name, tle.epoch.iso8601(0), session.tle_age_days()));
  if (a.initial.empty() && !global_options().quiet) {
    // On a terminal one line is rewritten in place; in a log, one line per stage.
    const bool terminal = isatty(STDERR_FILENO) != 0;
    fit_options.progress = [terminal, last = std::string()](const std::string& stage, double fraction) mutable {
      if (terminal) {
        fmt::print(stderr, "\r  global search: {:<44} {:5.1f} %", stage, 100.0 * fraction);
        if (fraction >= 1.0) fmt::print(stderr, "\n");
      } else if (stage != last) {
        fmt::print(stderr, "  global search: {} ({:.0f} %)\n", stage, 100.0 * fraction);
      }
      last = stage;
    };
  }
  std::optional<PlotWarmStart> figures;  // python3 and matplotlib load while the fit runs
  if (!a.no_plot) figures.emplace();
  const SessionFit fit = fit_session(session, fit_options);
  for (const std::string& note : fit.notes) info("  " + note + "\n");
  const Reconstruction& rec = fit.reconstruction;
  const FitResult& result = rec.fit;

  SessionOutputOptions output;
  output.directory = a.out;
  output.step_s = a.step_s;
  output.aem_path = a.aem;
  output.aem_frame = aem_reference_frame_from_name(a.frame);
  write_session_outputs(session, fit, fit_options, output);
  print_summary(result);
  print_physical(result, config.inertia);
  print_diagnostics(rec, fit.rejected);
  print_calibration(result);
  print_priors(result);
  if (fit.time_offset && !global_options().quiet)
    fmt::print(
        "  time-tag offset = {:.4g} +- {:.2g} s (true time = tag + offset; sigma {:.1f} nT without it, {} fits)\n",
        fit.time_offset->value_s, fit.time_offset->sigma_s, fit.time_offset->sigma_at_zero_nT, fit.time_offset->fits);
  print_gyro_check(fit);
  if (a.no_plot) remove_stale_figures(a.out);
  if (!a.no_plot) {
    std::string message;
    if (figures->render(a.out, &message)) info(fmt::format("  figures: {}/fit.png, fit.pdf, correlation.png\n", a.out));
    else fmt::print(stderr, "magrec: note: {}\n", message);
  }
  info(fmt::format("  wrote {}/report.json and motion.csv\n", a.out));
  if (!result.converged)
    throw FitNotConverged(
        fmt::format("the fit did not converge ({}); results written with \"converged\": false", result.termination));
  if (rec.diagnostics.suspect)
    throw FitSuspect(
        fmt::format("SUSPECT fit: a solution was written, but the residuals show it is not the minimum or "
                    "the model does not fit the data: {}",
                    rec.diagnostics.reason));
}

void setup_fit(CLI::App& app) {
  auto a = std::make_shared<FitArgs>();
  CLI::App* cmd =
      app.add_subcommand("fit", "Reconstruct the rotation of one session and estimate its parameters with sigmas");
  cmd->add_option("--tle", a->tle, "TLE file (2- or 3-line sets; the set nearest the session's middle is used)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--norad", a->norad, "Catalogue number of the satellite in a multi-object TLE file")
      ->check(CLI::Range(1L, 999999999L));
  cmd->add_option("--name", a->name, "Name (or part of it) of the satellite in a multi-object TLE file");
  cmd->add_option(
         "--measurements", a->measurements,
         "Measurements CSV: time,h1,h2,h3 or columns mapped by --columns (UTC; nT unless --units; device frame)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--columns", a->columns, "Columns of the measurements file: 'time=utc,h1=mag_x,h2=mag_y,h3=mag_z'");
  cmd->add_option("--units", a->units, "Unit of h1..h3 in the measurements file: nT, uT, mG, G, T");
  cmd->add_option("--time-format", a->time_format,
                  "Times of the measurements file: iso (extended, basic, year-day) or unix (seconds)");
  cmd->add_flag("--skip-bad-rows", a->skip_bad_rows,
                "Drop unreadable rows of the measurements (and gyro) file (counted in a warning)");
  cmd->add_option(
         "--gyro", a->gyro,
         "Gyro CSV to check the reconstructed angular velocity against (device frame; may be the measurements file)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--gyro-columns", a->gyro_columns, "Columns of the gyro file: 'time=utc,w1=acc_x,w2=acc_y,w3=acc_z'");
  cmd->add_option("--gyro-units", a->gyro_units,
                  "Unit of w1..w3 in the gyro file: deg/s or rad/s (required unless the header says)");
  cmd->add_option("--gyro-time-format", a->gyro_time_format,
                  "Times of the gyro file: iso or unix (default: as --time-format)");
  cmd->add_flag("--use-gyro", a->use_gyro,
                "Fit the gyro's rates too, with their own bias and noise (needs --gyro; the check is then not "
                "independent)");
  cmd->add_option("--gyro-sigma", a->gyro_sigma_deg_s,
                  "The gyro's white noise per axis [deg/s] with --use-gyro (default: estimated from the residuals)");
  cmd->add_option("--config", a->config, "FIT.toml with the options below and more (docs/cli.md)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--initial", a->initial, "Start from a report.json or truth.json instead of the global search")
      ->check(CLI::ExistingFile);
  cmd->add_option("--out", a->out, "Output directory")->capture_default_str();
  cmd->add_option("--fix", a->fix,
                  "Hold parameters fixed: 'lambda=1.2,alpha=0' (m1=0.01 [A m^2] with --inertia-kg-m2), or bare names "
                  "at the --initial file's value");
  cmd->add_option("--inertia-kg-m2", a->inertia_kg_m2,
                  "Moment of inertia I1 [kg m^2] (or I1,I2,I3, which also fixes lambda, mu): report inertia, dipole "
                  "and torque in SI");
  cmd->add_option("--prior", a->priors,
                  "Gaussian prior NAME=VALUE:SIGMA in the parameter's unit ('lambda=5.6:0.3,mu=0.82:0.05'), or "
                  "inertia=I1,I2,I3:SIGMA [kg m^2] (principal moments, axis order of the fit); repeatable");
  cmd->add_flag("--estimate-time-offset", a->time_offset,
                "Also estimate the magnetometer's time-tag offset dt [s] against the orbit (true time = tag + dt)");
  cmd->add_option("--from", a->from, "Use measurements from this UTC time on");
  cmd->add_option("--to", a->to, "Use measurements up to this UTC time");
  cmd->add_option("--max-iterations", a->max_iterations, "Trust-region iterations (0: evaluate at the initial values)");
  cmd->add_option("--threads", a->threads, "Worker threads of the global search")->check(CLI::Range(1, 256));
  cmd->add_option("--seed", a->seed, "Seed of the global search's choices (results are reproducible)");
  cmd->add_option("--robust", a->robust, "Robust loss for outliers: none, huber, cauchy")
      ->check(CLI::IsMember({"none", "huber", "cauchy"}));
  cmd->add_option("--robust-scale", a->robust_scale_nT,
                  "Scale of the robust loss [nT] (default: 3 robust sigma of the plain fit's residuals)");
  cmd->add_option("--aem", a->aem, "Also write the attitude as a CCSDS AEM 2.0 file");
  cmd->add_option("--search-budget", a->search_budget_s,
                  "Wall time [s] the global search may spend on further rounds while the fit is suspect "
                  "(default: ten times the first round, 60-900 s)")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--search-rounds", a->search_rounds, "Rounds of the global search at most (default 8)")
      ->check(CLI::Range(1, 100));
  cmd->add_flag(
      "--keep-outliers", a->keep_outliers,
      "Do not exclude gross outliers (zero rows, field magnitudes far from IGRF's) or residuals beyond 6 robust sigma");
  cmd->add_option("--frame", a->frame, "Reference frame of the AEM attitude: TEME or GCRF")
      ->capture_default_str()
      ->check(CLI::IsMember({"TEME", "GCRF"}, CLI::ignore_case));
  cmd->add_option("--step", a->step_s, "Also write motion-grid.csv (and the AEM) on a uniform grid of this step [s]")
      ->check(CLI::PositiveNumber);
  cmd->add_option("--calibration", a->calibration,
                  "Magnetometer calibration S in h = S A h + bias: auto (default: chosen from the data), none, scale, "
                  "symmetric, full")
      ->check(CLI::IsMember({"auto", "none", "scale", "symmetric", "full"}));
  cmd->add_flag("--bias-drift", a->bias_drift, "Also estimate a linear drift of the bias [nT/s]");
  cmd->add_option(
      "--bias-regressors", a->bias_regressors,
      "Columns of the measurements file the bias follows linearly: 'sun2,sun3' (nT per unit of each, per axis); "
      "'none' for none, whatever the configuration file lists");
  cmd->add_flag("--bias-eclipse", a->bias_eclipse,
                "Also fit a bias step in the Earth's shadow (eclipse indicator from the orbit and the Sun)");
  cmd->add_option("--bias-eclipse-relax", a->bias_eclipse_relax,
                  "Also fit first-order responses of the eclipse indicator with these time constants [s]: '600,1800'");
  cmd->add_option("--torque-axis", a->torque_axis,
                  "Also estimate a constant body-frame torque about principal axis 1, 2 or 3, as epsilon = torque / "
                  "I_k [rad/s^2]")
      ->check(CLI::Range(1, 3));
  cmd->add_flag("--torque-rate", a->torque_rate,
                "With --torque-axis: let that torque change linearly in time, epsilon + epsilon_rate t (t since t1), "
                "and estimate epsilon_rate [rad/s^3]");
  cmd->add_flag("--no-plot", a->no_plot, "Do not draw fit.png / fit.pdf / correlation.png");
  cmd->footer(
      "Examples:\n"
      "  magrec fit --tle sat.tle --measurements session.csv --out result\n"
      "  magrec fit --tle sat.tle --measurements session.csv --initial result/report.json --fix lambda,mu\n"
      "Exit codes: 0 converged and good, 1 not converged (results still written), 2 bad input, 3 internal error,\n"
      "  4 suspect: a solution was written, but the residuals show it is not the minimum or the model does not\n"
      "  fit the data, or the search found another solution almost as good far from it (report.json\n"
      "  \"diagnostics\" says why).");
  cmd->callback([a] { run_fit(*a); });
}

}  // namespace

MAGREC_COMMAND(40, setup_fit);

}  // namespace magrec::cli
