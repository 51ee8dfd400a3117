// fit_session(): the whole estimation of one Session as `magrec fit` runs it — the options
// checked once, the start (the global search, or a report.json / truth.json carried forward to
// the session's first sample), reconstruct() (estimate/reconstruct.hpp), the samples it rejected
// mapped back to times and file lines, the check against the session's gyro when it has one —
// and the outputs of a fit: report.json (with its diagnostics, search and gyro_check blocks),
// motion.csv, gyro-check.csv, motion-grid.csv and the CCSDS AEM.
//
// The CLI, the Python module and `magrec batch` call these, so that a fit gives the same numbers
// and the same report whichever of them ran it.
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "magrec/estimate/gyro_check.hpp"
#include "magrec/estimate/reconstruct.hpp"
#include "magrec/io/aem.hpp"
#include "magrec/io/fit_config.hpp"
#include "magrec/io/motion_csv.hpp"
#include "magrec/io/report_json.hpp"
#include "magrec/pipeline/session.hpp"
#include "magrec/pipeline/time_offset.hpp"

namespace magrec {

struct SessionFitOptions {
  FitConfig config;          // fit options, calibration, integrator (the window is the Session's)
  std::string initial_path;  // a report.json or truth.json to start from; "": the global search
  // The initial file's text when the caller has it already (the Python module's dict or earlier
  // result); `initial_path` then only names it in messages.
  std::optional<std::string> initial_text;
  std::string config_path;                // the FIT.toml `config` came from ("": none), recorded in the report
  std::string fix_source = "--fix";       // names the fixed list in messages ("--fix", "FIT.toml [fit.fix]")
  std::optional<double> search_budget_s;  // nullopt: automatic (search_budget_for())
  int max_search_rounds = 8;
  bool screen_outliers = true;
  // Progress of the global search: stage name and fraction done (may be empty).
  std::function<void(const std::string& stage, double fraction)> progress;
};

// The fit options in the model's units: the fixed set with SI dipole names converted and, with
// the whole principal inertia given, lambda and mu fixed (fixed_in_model_units()).
FitOptions model_fit_options(const SessionFitOptions& options);

// Checks the options alone (fixed values in range, a robust scale only with a robust loss, values
// for every fixed parameter when there is no initial file). Throws InputError naming the option.
void check_session_fit_options(const SessionFitOptions& options);

struct SessionFit {
  Reconstruction reconstruction;
  std::vector<RejectedRecord> rejected;  // the rejected samples with their times and file lines
  std::vector<std::string> notes;        // what was done beyond the plain fit (an --initial state carried forward)
  // The fitted motion against the session's gyro (when it has one), and what it warns of.
  std::optional<GyroComparison> gyro;
  // The fitted states at the samples of the fit (reconstruction.model's times), integrated once
  // for the inertia excitation and motion.csv.
  std::vector<RotationalState> states;
  std::vector<std::string> warnings;
  // The environment of the fit: the session's, or with --estimate-time-offset the one at the
  // estimated offset (its t1 is then the first tag + δt); the outputs' times follow it.
  std::shared_ptr<const SessionEnvironment> environment;
  std::optional<TimeOffsetEstimate> time_offset;
};

// The RMS per axis [deg/s] above which the reconstructed ω is said to disagree with the gyro: the
// acceptance bound of issue 14 for the real-data targets.
inline constexpr double kGyroCheckBound_deg_s = 0.5;

// The warnings of a gyro check: one naming each axis whose RMS exceeds kGyroCheckBound_deg_s, and
// a hint when the gyro's rates are ~57 times the model's or ~1/57 of them (a unit mix-up).
std::vector<std::string> gyro_check_warnings(const GyroComparison& check, const std::string& gyro_source);

// Checks the options, builds the start and runs reconstruct(); with a gyro in the session, then
// compares the fitted motion with it (compare_with_gyro). Throws InputError for bad options or a
// bad initial file, NumericalError when the model cannot be evaluated.
SessionFit fit_session(const Session& session, const SessionFitOptions& options);

// The report of a fit: report_to_json() with the TLE, the session's warnings, "diagnostics",
// "search" (no wall times, so that reports are byte-identical across machines and threads),
// "inputs" (role, path, bytes, SHA-256 of every file read), "options" (every option that
// shapes the result, so that the report says how to reproduce it) and "gyro_check" (null
// without a gyro): file, samples_used, bias_deg_s, rms_deg_s, rms_total_deg_s, max_abs_deg_s,
// bound_rms_deg_s, frame "device", independent (false when the fit used the gyro as data), table
// "gyro-check.csv"; the gyro's warnings are in "warnings". With --use-gyro also "gyro_fusion"
// (gyro_fusion_to_json).
nlohmann::json session_options_json(const SessionFitOptions& options);
nlohmann::json session_report_json(const Session& session, const SessionFit& fit, const SessionFitOptions& options);

// report.json's "physical" (with --inertia-kg-m2; null without): I1, I2, I3 [kg m^2], m1..m3
// [A m^2] and, with a torque axis, torque [N m] (and its axis), each {value, sigma, unit, given}.
nlohmann::json physical_json(const FitResult& fit, const InertiaInput& inertia);
// `fitted_to_gyro`: the fit used the gyro as data (--use-gyro), so the check is not independent
// ("independent": false).
nlohmann::json gyro_check_json(const GyroComparison& check, const std::string& gyro_source, bool fitted_to_gyro);
// gyro-check.csv: `time,t_s,omega_gyro1_deg_s,omega_gyro2_deg_s,omega_gyro3_deg_s,
// omega_model1_deg_s,omega_model2_deg_s,omega_model3_deg_s`, UTC ISO-8601 times, s since t1, the
// gyro (its fitted bias removed) and the model A ω_B per device axis, deg/s.
std::string format_gyro_check_csv(const Session& session, const GyroComparison& check);

// The motion at the samples (motion.csv's records).
std::vector<MotionRecord> session_motion(const Session& session, const SessionFit& fit);
// The motion on a uniform grid of `step_s` from t1 to the last sample (motion-grid.csv's records).
std::vector<MotionRecord> session_motion_on_grid(const Session& session, const SessionFit& fit, double step_s,
                                                 const IntegratorOptions& integrator);

struct SessionOutputOptions {
  std::string directory;         // report.json, motion.csv (gyro-check.csv, motion-grid.csv) go here; must exist
  std::optional<double> step_s;  // also motion-grid.csv on this grid (and the AEM on it)
  std::string aem_path;          // "": no AEM
  AemReferenceFrame aem_frame = AemReferenceFrame::kTeme;
};

// Writes the outputs, each atomically (core/atomic_file.hpp); returns the report written. Without
// a gyro check, a gyro-check.csv left by an earlier fit in the directory is removed.
nlohmann::json write_session_outputs(const Session& session, const SessionFit& fit,
                                     const SessionFitOptions& fit_options, const SessionOutputOptions& output);

}  // namespace magrec
