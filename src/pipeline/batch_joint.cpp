// The joint fit of a batch's good sessions and joint.json (pipeline/batch_joint.hpp): the
// sessions built from the batch's results, then fitted (on threads, or over MPI ranks through a
// predictor the caller makes).
#include "magrec/pipeline/batch_joint.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <set>
#include <utility>

#include <fmt/format.h>

#include "magrec/core/error.hpp"
#include "magrec/io/report_json.hpp"
#include "magrec/pipeline/bias_regressors.hpp"
#include "magrec/pipeline/session.hpp"

namespace magrec {
namespace {

nlohmann::json joint_number(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

}  // namespace

BatchJointSessions batch_joint_sessions(const BatchManifest& manifest, const std::vector<BatchSessionResult>& results,
                                        const BatchOptions& options, const std::string& shared) {
  BatchJointSessions out;
  JointFitOptions& joint_options = out.options;
  const SharedParameters selection = parse_shared_parameters(shared, "--joint");
  joint_options.shared.clear();
  for (const int i : selection.indices)
    joint_options.shared.push_back(fit_parameter_names()[static_cast<std::size_t>(i)]);
  if (selection.calibration) joint_options.shared.push_back("calibration");
  joint_options.threads = std::max(1, options.threads);

  std::vector<JointSession>& sessions = out.sessions;
  std::set<std::string> modes;
  bool drift = false;
  for (std::size_t k = 0; k < results.size() && k < manifest.sessions.size(); ++k) {
    const BatchSessionResult& r = results[k];
    if (r.exit_code != 0 || !r.report.is_object()) {
      out.warnings.push_back(
          fmt::format("session {} left out of the joint fit: not good (exit {})", r.id, r.exit_code));
      continue;
    }
    const BatchManifestEntry& e = manifest.sessions[k];
    const FitConfig config = batch_session_config(e, options, 1);
    if (config.use_gyro)
      throw InputError(InputLocation{manifest.source, 0, "--joint"},
                       fmt::format("session {} fitted with the gyro as data (use = true under [gyro]): the joint "
                                   "fit uses the magnetometers alone, and its consistency test would compare "
                                   "unlike fits; drop the gyro's use for a joint fit",
                                   r.id));
    const Session s = Session::from_files(e.measurements_path, e.tle_path, config);
    std::set<std::string> rejected;
    if (const auto d = r.report.find("diagnostics"); d != r.report.end() && d->is_object())
      for (const nlohmann::json& x : d->value("rejected", nlohmann::json::array()))
        rejected.insert(x.value("time", ""));
    std::vector<double> t_s;
    std::vector<Eigen::Index> columns;
    for (std::size_t n = 0; n < s.t_s().size(); ++n)
      if (!rejected.count(s.measurements().time[n].iso8601(3))) {
        t_s.push_back(s.t_s()[n]);
        columns.push_back(static_cast<Eigen::Index>(n));
      }
    Eigen::Matrix3Xd h(3, static_cast<Eigen::Index>(columns.size()));
    for (std::size_t c = 0; c < columns.size(); ++c)
      h.col(static_cast<Eigen::Index>(c)) = s.measurements().h_device_nT.col(columns[c]);
    const std::filesystem::path report_path = std::filesystem::path(options.out_dir) / r.id / "report.json";
    const InitialValues start = read_initial_json(report_path.string());
    auto model = std::make_shared<MeasurementForwardModel>(
        std::make_unique<MeasurementModel>(s.environment(), t_s, config.integrator));
    const nlohmann::json calibration = r.report.value("calibration", nlohmann::json::object());
    // The bias regressors its fit used (a constant one was left out there, and is here), on the
    // samples kept.
    std::set<std::string> used;
    for (const nlohmann::json& x : calibration.value("bias_regressors", nlohmann::json::array()))
      used.insert(x.value("name", ""));
    std::vector<BiasRegressor> regressors;
    for (BiasRegressor& g : session_bias_regressors(s, config.bias, config.dut1_s, config.options.bias_drift)) {
      if (!used.count(g.name)) continue;
      std::vector<double> kept;
      for (const Eigen::Index c : columns) kept.push_back(g.values[static_cast<std::size_t>(c)]);
      g.values = std::move(kept);
      regressors.push_back(std::move(g));
    }
    sessions.push_back(JointSession{r.id, model, h, start.guess, config.options.fixed, std::move(regressors)});
    out.ids.push_back(r.id);
    modes.insert(calibration.value("mode", std::string("none")));
    drift = drift || calibration.value("bias_drift", false);
  }
  if (sessions.empty())
    throw InputError(InputLocation{manifest.source, 0, "--joint"}, "no good session to fit jointly");
  // Shared names are not each session's own fixed ones.
  for (JointSession& js : sessions)
    for (const std::string& name : joint_options.shared) js.fixed.by_name.erase(name);
  // The calibration mode: the sessions' when they agree. Else, each session's own S is dropped
  // (none); a shared S takes the most general of their modes.
  Calibration widest = Calibration::kNone;
  for (Calibration c : {Calibration::kNone, Calibration::kScale, Calibration::kSymmetric, Calibration::kFull})
    if (modes.count(std::string(calibration_name(c)))) widest = c;
  if (modes.size() == 1 || selection.calibration) {
    joint_options.fit.calibration = widest;
    if (modes.size() > 1)
      out.warnings.push_back(fmt::format("the sessions' fits chose different calibrations; the shared one is {}",
                                         calibration_name(widest)));
  } else {
    out.warnings.push_back("the sessions' fits chose different calibrations; the joint fit uses none");
  }
  if (selection.calibration && widest == Calibration::kNone)
    throw InputError(InputLocation{manifest.source, 0, "--joint"},
                     "calibration cannot be shared: the sessions were fitted without one (give them a calibration "
                     "mode: calibration = \"symmetric\" under [fit] in the FIT.toml the manifest names as config)");
  joint_options.fit.bias_drift = drift;
  return out;
}

BatchJointFit run_batch_joint_fit(const BatchManifest& manifest, const std::vector<BatchSessionResult>& results,
                                  const BatchOptions& options, const std::string& shared,
                                  const JointPredictorFactory& predictor) {
  BatchJointSessions joint = batch_joint_sessions(manifest, results, options, shared);
  if (predictor) joint.options.predictor = predictor(joint.sessions);
  BatchJointFit out;
  out.ids = std::move(joint.ids);
  out.warnings = std::move(joint.warnings);
  out.result = joint_fit(joint.sessions, joint.options);
  for (const std::string& id : out.ids) {
    const auto r =
        std::find_if(results.begin(), results.end(), [&](const BatchSessionResult& x) { return x.id == id; });
    const nlohmann::json& report = r->report;
    out.separate.push_back(SeparateFit{report.value("phi_nT2", 0.0), report.value("degrees_of_freedom", 0.0),
                                       report.value("sigma_nT", 0.0)});
  }
  out.consistency = joint_consistency(out.result, out.separate);
  // The median start can lead to a compromise minimum when the sessions' own fits are far apart
  // (an inertia the data barely determine: SUCHAI-3's windows give λ from 0.04 to 7.8). Then the
  // joint fit is started again from each session's own values of the shared parameters (at most
  // kMaxRestarts, in manifest order) and the lowest Φ kept; the test is made on that one.
  constexpr std::size_t kMaxRestarts = 8;
  if (out.consistency.suspect && joint.sessions.size() > 1) {
    std::size_t tried = 0, from = joint.sessions.size();
    for (std::size_t k = 0; k < joint.sessions.size() && tried < kMaxRestarts; ++k, ++tried) {
      JointFitOptions restart = joint.options;
      const InitialGuess& g = joint.sessions[k].initial;
      const auto packed = pack_parameters(g.state, g.parameters);
      for (const std::string& name : restart.shared)
        if (const int j = fit_parameter_index(name); j >= 0) restart.shared_initial[name] = packed[j];
      try {
        JointFitResult r = joint_fit(joint.sessions, restart);
        if (r.converged && r.phi_nT2 < out.result.phi_nT2) {
          out.result = std::move(r);
          from = k;
        }
      } catch (const NumericalError&) {
      } catch (const InputError&) {  // e.g. no physical start for a session's own ratio with it
      }
    }
    out.consistency = joint_consistency(out.result, out.separate);
    out.warnings.push_back(
        from < joint.sessions.size()
            ? fmt::format("the joint fit from the median start was suspect; of {} restarts from the sessions' own "
                          "values, the one from {}'s has the lowest Phi and is kept",
                          tried, out.ids[from])
            : fmt::format("the joint fit from the median start was suspect; none of {} restarts from the sessions' "
                          "own values reached a lower Phi",
                          tried));
  }
  if (out.consistency.suspect) out.warnings.insert(out.warnings.begin(), out.consistency.reason);
  for (const std::string& w : out.result.warnings) out.warnings.push_back(w);
  return out;
}

nlohmann::json batch_joint_to_json(const BatchJointFit& joint) {
  const JointFitResult& r = joint.result;
  const auto& units = fit_parameter_units();
  nlohmann::json shared = nlohmann::json::object();
  for (std::size_t k = 0; k < r.shared_names.size(); ++k)
    shared[r.shared_names[k]] = {{"value", joint_number(r.shared_value[static_cast<Eigen::Index>(k)])},
                                 {"sigma", joint_number(r.shared_sigma[static_cast<Eigen::Index>(k)])},
                                 {"unit", units[static_cast<std::size_t>(r.shared_indices[k])]},
                                 {"held", !r.shared_free[k]}};
  nlohmann::json calibration = nullptr;
  if (r.shared_calibration != Calibration::kNone) {
    calibration = {{"mode", calibration_name(r.shared_calibration)}};
    for (std::size_t e = 0; e < r.calibration_names.size(); ++e)
      calibration[r.calibration_names[e]] = {{"value", joint_number(r.calibration_value[static_cast<Eigen::Index>(e)])},
                                             {"sigma", joint_number(r.calibration_sigma[static_cast<Eigen::Index>(e)])},
                                             {"unit", "1"}};
  }
  const JointConsistency& c = joint.consistency;
  const nlohmann::json consistency = {{"test", "Phi_joint - sum of the separate Phi against chi-square"},
                                      {"delta_phi_nT2", joint_number(c.delta_phi_nT2)},
                                      {"pooled_sigma_nT", joint_number(c.pooled_sigma_nT)},
                                      {"statistic", joint_number(c.statistic)},
                                      {"degrees_of_freedom", joint_number(c.degrees_of_freedom)},
                                      {"p_value", joint_number(c.p_value)}};
  nlohmann::json sessions = nlohmann::json::array();
  for (std::size_t s = 0; s < r.sessions.size(); ++s) {
    const FitResult& f = r.sessions[s];
    nlohmann::json own = nlohmann::json::object();
    for (const int i : report_parameter_indices()) {
      const auto u = static_cast<std::size_t>(i);
      if (std::find(r.shared_indices.begin(), r.shared_indices.end(), i) != r.shared_indices.end()) continue;
      own[fit_parameter_names()[u]] = {
          {"value", joint_number(f.value[u])}, {"sigma", joint_number(f.sigma[u])}, {"unit", units[u]}};
    }
    sessions.push_back(
        {{"id", joint.ids[s]},
         {"t1", f.t1.iso8601(3)},
         {"N", f.N},
         {"sigma_nT", joint_number(f.sigma_nT)},
         {"separate_sigma_nT", joint_number(s < joint.separate.size() ? joint.separate[s].sigma_nT : std::nan(""))},
         {"omega_rad_s",
          {f.initial_state.omega_body_rad_s[0], f.initial_state.omega_body_rad_s[1],
           f.initial_state.omega_body_rad_s[2]}},
         {"quaternion",
          {f.initial_state.q_body_to_teme[0], f.initial_state.q_body_to_teme[1], f.initial_state.q_body_to_teme[2],
           f.initial_state.q_body_to_teme[3]}},
         {"bias_nT", {f.bias_nT[0], f.bias_nT[1], f.bias_nT[2]}},
         {"parameters", own}});
  }
  const auto matrix = [](const Eigen::MatrixXd& m) {
    nlohmann::json rows = nlohmann::json::array();
    for (Eigen::Index i = 0; i < m.rows(); ++i) {
      nlohmann::json row = nlohmann::json::array();
      for (Eigen::Index j = 0; j < m.cols(); ++j) row.push_back(joint_number(m(i, j)));
      rows.push_back(row);
    }
    return rows;
  };
  return {{"shared", shared},
          {"shared_calibration", calibration},
          {"sessions", sessions},
          {"N_total", r.N_total},
          {"phi_nT2", joint_number(r.phi_nT2)},
          {"degrees_of_freedom", joint_number(r.degrees_of_freedom)},
          {"sigma_nT", joint_number(r.sigma_nT)},
          {"converged", r.converged},
          {"verdict", !r.converged || c.suspect ? "suspect" : "good"},
          {"reason", c.suspect ? c.reason : (!r.converged ? "the joint fit did not converge" : "")},
          {"consistency", consistency},
          {"iterations", r.iterations},
          {"termination", r.termination},
          {"parameter_order", r.parameter_order},
          {"covariance", matrix(r.covariance)},
          {"correlation", matrix(r.correlation)},
          {"warnings", joint.warnings}};
}

}  // namespace magrec
