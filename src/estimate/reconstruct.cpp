// The estimation pipeline of one session: outlier screening, global search with escalation,
// local fit, residual rejection, diagnostics (reconstruct.hpp). Units: s, nT.
#include "magrec/estimate/reconstruct.hpp"

#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <Eigen/QR>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include "magrec/core/error.hpp"
#include "magrec/core/robust_stats.hpp"
#include "magrec/estimate/body_frame_convention.hpp"

namespace magrec {

namespace {

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point start) { return std::chrono::duration<double>(Clock::now() - start).count(); }

// One fit from `guess` on the samples `used`, with residual outliers rejected and refitted.
struct Attempt {
  FitResult fit;
  FitDiagnostics diagnostics;
  std::vector<std::size_t> used;
  std::vector<RejectedSample> rejected;  // by the residual screen
  std::unique_ptr<MeasurementModel> model;
};

bool better(const Attempt& a, const Attempt& b) {
  if (a.diagnostics.suspect != b.diagnostics.suspect) return !a.diagnostics.suspect;
  if (a.fit.prior.empty()) return a.fit.sigma_nT < b.fit.sigma_nT;
  // With priors: the lower −log posterior, Φ/σ² + penalty, both with the smaller σ (per degree of
  // freedom, as the attempts may have rejected different samples).
  const double s2 = std::pow(std::min(a.fit.sigma_nT, b.fit.sigma_nT), 2);
  const auto objective = [s2](const Attempt& x) {
    return (x.fit.phi_nT2 / s2 + x.fit.prior.penalty) / std::max(x.fit.degrees_of_freedom, 1.0);
  };
  return objective(a) < objective(b);
}

// Where one of the search's fits ended, in the body-frame convention, for the ambiguity test. It
// need not have converged: any point within the Δχ² of the best and far from it shows that the
// data do not pin the answer down to its formal σ's.
struct Minimum {
  double phi_nT2 = 0.0;
  std::size_t samples = 0;
  Calibration calibration = Calibration::kNone;
  std::array<double, kNumFitParameters> value{}, sigma{};
  std::array<bool, kNumFitParameters> free{};
};

// nullopt for a fit not in the convention (its values would be those of relabelled axes:
// body_frame_convention.hpp).
std::optional<Minimum> minimum_of(const Attempt& a) {
  RotationalState state = a.fit.initial_state;
  ModelParameters params = a.fit.parameters;
  if (!canonicalise_body_frame(state, params).isIdentity()) return std::nullopt;
  return Minimum{a.fit.phi_nT2, a.used.size(), a.fit.calibration.mode, a.fit.value, a.fit.sigma, a.fit.free};
}

// The problem, in words, when another of `minima` fits the same samples with the same calibration
// within policy.ambiguity_delta_chi2 of `best` and lies more than ambiguity_separation_sigma of
// best's σ from it in a model parameter; empty otherwise.
std::string ambiguity(const Attempt& best, const std::vector<Minimum>& minima, const DiagnosticsPolicy& policy) {
  const std::optional<Minimum> b = minimum_of(best);
  if (!b || !(best.fit.sigma_nT > 0.0)) return {};
  const double s2 = best.fit.sigma_nT * best.fit.sigma_nT;
  for (const Minimum& m : minima) {
    if (m.samples != b->samples || m.calibration != b->calibration) continue;
    const double delta_chi2 = (m.phi_nT2 - b->phi_nT2) / s2;
    if (std::abs(delta_chi2) > policy.ambiguity_delta_chi2) continue;
    int far = -1;
    double separation = 0.0;
    for (int j : report_parameter_indices()) {
      const auto i = static_cast<std::size_t>(j);
      if (!b->free[i] || !m.free[i] || !(b->sigma[i] > 0.0)) continue;
      const double z = std::abs(m.value[i] - b->value[i]) / b->sigma[i];
      if (z > separation) {
        separation = z;
        far = j;
      }
    }
    if (separation <= policy.ambiguity_separation_sigma) continue;
    const auto i = static_cast<std::size_t>(far);
    return fmt::format(
        "the search also reached a solution almost as good (delta chi2 = {:.2g}) with {} = {:.4g} against {:.4g} "
        "here, {:.0f} sigma away: the data do not single out one solution and the formal sigmas understate the "
        "uncertainty (give a longer session, or fix or put priors on the parameters)",
        delta_chi2, fit_parameter_names()[i], m.value[i], b->value[i], separation);
  }
  return {};
}

// A good verdict on so few samples that it is not decisive (DiagnosticsPolicy::
// confirm_below_samples): the search goes on as for a suspect one.
bool needs_confirmation(const Attempt& a, const DiagnosticsPolicy& policy) {
  const std::size_t n = a.used.size();
  if (a.diagnostics.suspect || n >= policy.confirm_below_samples || n == 0) return false;
  const FitDiagnostics& d = a.diagnostics;
  double max_lag1 = 0.0;
  for (double r : d.lag1_autocorrelation) max_lag1 = std::max(max_lag1, std::abs(r));
  return !d.noise.resolved || !(d.sigma_ratio <= policy.confirm_max_sigma_ratio) ||
         max_lag1 > policy.confirm_lag1_standard_errors / std::sqrt(static_cast<double>(n));
}

// Starts `policy.probe_sigma` σ along each side of the least determined directions of `fit`
// (DiagnosticsPolicy: valley probes), physical ones only; none unless two free parameters
// correlate beyond policy.probe_above_correlation.
std::vector<InitialGuess> valley_probes(const FitResult& fit, const DiagnosticsPolicy& policy) {
  std::vector<InitialGuess> out;
  const Eigen::Index m = fit.correlation.rows();
  if (m < 2 || fit.covariance.rows() != m || static_cast<Eigen::Index>(fit.free_indices.size()) != m) return out;
  double worst = 0.0;
  for (Eigen::Index i = 0; i < m; ++i)
    for (Eigen::Index j = 0; j < i; ++j) worst = std::max(worst, std::abs(fit.correlation(i, j)));
  const Eigen::VectorXd sigma = fit.covariance.diagonal().cwiseMax(0.0).cwiseSqrt();
  if (!(worst > policy.probe_above_correlation) || !sigma.allFinite() || !fit.correlation.allFinite()) return out;
  const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eigen(fit.correlation);  // ascending
  for (int e = 0; e < policy.probe_directions && e < m; ++e) {
    const Eigen::Index col = m - 1 - e;
    if (!(eigen.eigenvalues()[col] > 0.0)) continue;
    const Eigen::VectorXd step =
        std::sqrt(eigen.eigenvalues()[col]) * eigen.eigenvectors().col(col).cwiseProduct(sigma);
    for (const double k : {-policy.probe_sigma, policy.probe_sigma}) {
      InitialGuess g{fit.initial_state, fit.parameters};
      displace_parameters(fit.free_indices, k * step, g.state, g.parameters);
      if (inertia_ratios_physical(g.parameters.lambda, g.parameters.mu)) out.push_back(g);
    }
  }
  return out;
}

struct Subset {
  std::vector<double> t;
  Eigen::Matrix3Xd h;
};

Subset subset(const std::vector<double>& t, const Eigen::Matrix3Xd& h, const std::vector<std::size_t>& used) {
  Subset s;
  s.t.reserve(used.size());
  s.h.resize(3, static_cast<Eigen::Index>(used.size()));
  for (std::size_t k = 0; k < used.size(); ++k) {
    s.t.push_back(t[used[k]]);
    s.h.col(static_cast<Eigen::Index>(k)) = h.col(static_cast<Eigen::Index>(used[k]));
  }
  return s;
}

Attempt fit_and_screen(const std::shared_ptr<const Environment>& environment, const std::vector<double>& t,
                       const Eigen::Matrix3Xd& h, const IntegratorOptions& integrator, InitialGuess guess,
                       std::vector<std::size_t> used, std::size_t gross_rejected, const ReconstructOptions& options,
                       bool start_near_minimum) {
  Attempt a;
  constexpr int kMaxPasses = 4;
  bool relabel_allowed = !options.calibration || *options.calibration != Calibration::kFull;
  relabel_allowed = relabel_allowed && relabelling_allowed(options.fit.fixed);
  // A torque is about the axis the user named in the fit's labelling: relabelling would move it.
  relabel_allowed = relabel_allowed && options.fit.torque_axis == 0 && guess.parameters.torque_axis == 0;
  for (int pass = 0;; ++pass) {
    Subset s = subset(t, h, used);
    a.model = std::make_unique<MeasurementModel>(environment, s.t, integrator);
    FitOptions fit_options = options.fit;
    fit_options.bias_regressors = regressors_at(options.bias_regressors, used);
    // The coarse first phase pays only from a far start: not from the search's minima, nor for
    // the refits below (iss_0p01dps_12h_other_axis: 22.1 s with it there, 12.7 s without).
    if (start_near_minimum || pass > 0) fit_options.coarse_tolerance_factor = 1.0;
    const auto fit_with = [&](const InitialGuess& start, const FitOptions& fo) {
      if (!options.calibration) return fit_choosing_calibration(MeasurementForwardModel(*a.model), s.h, start, fo);
      FitOptions calibrated = fo;
      calibrated.calibration = *options.calibration;
      FitResult r = fit(*a.model, s.h, start, calibrated);
      r.calibration.chosen_by = "requested (--calibration or fit.calibration)";
      return r;
    };
    const auto fit_from = [&](const InitialGuess& start) { return fit_with(start, fit_options); };
    a.fit = fit_from(guess);
    // A minimum reached in a relabelled body frame (the device matrix far from I, e.g. α near π)
    // is the same motion as its canonical image (body_frame_convention.hpp), which has the same Φ:
    // refit from there so that the report follows the convention.
    // Along a flat direction (a near-symmetric body's α) the refit can move on to another
    // relabelled point: at most three relabellings (sweep session s012).
    for (int relabel = 0; relabel < 3 && relabel_allowed; ++relabel) {
      InitialGuess canonical{a.fit.initial_state, a.fit.parameters};
      if (canonicalise_body_frame(canonical.state, canonical.parameters).isIdentity()) break;
      FitOptions near = fit_options;
      near.coarse_tolerance_factor = 1.0;
      FitResult refit = fit_with(canonical, near);
      if (!refit.converged || refit.phi_nT2 > a.fit.phi_nT2 * (1.0 + 1e-6)) break;
      a.fit = std::move(refit);
    }
    if (!options.screen_outliers || pass + 1 == kMaxPasses) {
      a.used = used;
      a.diagnostics =
          diagnose_fit(s.t, s.h, a.fit, static_cast<int>(gross_rejected + a.rejected.size()), options.policy);
      return a;
    }
    const std::vector<std::size_t> out =
        residual_outliers(a.fit.residual_nT, options.residual_outlier_sigma, options.policy.max_rejected_fraction);
    if (out.empty()) {
      a.used = used;
      a.diagnostics =
          diagnose_fit(s.t, s.h, a.fit, static_cast<int>(gross_rejected + a.rejected.size()), options.policy);
      return a;
    }
    std::vector<double> norms(static_cast<std::size_t>(a.fit.residual_nT.cols()));
    for (std::size_t k = 0; k < norms.size(); ++k)
      norms[k] = a.fit.residual_nT.col(static_cast<Eigen::Index>(k)).norm();
    const double robust_sigma = median_of(norms) / kChi3Median;
    std::vector<bool> drop(used.size(), false);
    for (std::size_t k : out) {
      drop[k] = true;
      a.rejected.push_back({used[k], fmt::format("residual |r| = {:.0f} nT, {:.1f} robust sigma ({:.0f} nT) of the fit",
                                                 norms[k], norms[k] / robust_sigma, robust_sigma)});
    }
    std::vector<std::size_t> kept;
    for (std::size_t k = 0; k < used.size(); ++k)
      if (!drop[k]) kept.push_back(used[k]);
    used = std::move(kept);
    guess.state = a.fit.initial_state;
    guess.parameters = a.fit.parameters;
  }
}

// The search options of escalation round `round` (0: as given) and a description of them.
GlobalSearchSettings schedule_of(const GlobalSearchSettings& base, int round, std::string& text) {
  GlobalSearchSettings s = base;
  if (round == 0) {
    text = "as configured";
    return s;
  }
  s.seed = base.seed + static_cast<std::uint64_t>(round);
  const int more = 1 + (round - 1) / 3;  // grows every third round
  const GlobalSearchPolicy& b = base.policy;
  GlobalSearchPolicy& p = s.policy;
  p.rate_peaks = b.rate_peaks + 2 * more;
  p.directions = b.directions * (1 + more);
  p.kinematic_keep = b.kinematic_keep * (1 + more);
  p.dynamic_keep = b.dynamic_keep + 2 * more;
  static constexpr double kTurns[] = {1.0, 0.5, 2.0};
  p.first_window_turns = b.first_window_turns * kTurns[(round - 1) % 3];
  p.window_growth = (round - 1) % 3 == 0 ? b.window_growth : 1.5;
  text = fmt::format("seed {}, {} rate peaks, {} directions, keep {}/{}, first window {:.2g} turns, growth x{:.2g}",
                     s.seed, p.rate_peaks, p.directions, p.kinematic_keep, p.dynamic_keep, p.first_window_turns,
                     p.window_growth);
  return s;
}

}  // namespace

std::vector<BiasRegressor> regressors_at(const std::vector<BiasRegressor>& all, const std::vector<std::size_t>& used) {
  std::vector<BiasRegressor> out;
  for (const BiasRegressor& r : all) {
    BiasRegressor& at = out.emplace_back(BiasRegressor{r.name, r.unit, {}});
    at.values.reserve(used.size());
    for (std::size_t k : used) at.values.push_back(r.values[k]);
  }
  return out;
}

double search_budget_for(double first_round_s) { return std::clamp(10.0 * first_round_s, 60.0, 900.0); }

MagnitudeCalibrationTest magnitude_calibration_test(const Eigen::Matrix3Xd& h_nT,
                                                    const Eigen::VectorXd& field_magnitude_nT) {
  const Eigen::Index n = h_nT.cols();
  MagnitudeCalibrationTest out;
  if (n < 30) {
    out.statistic = std::numeric_limits<double>::quiet_NaN();
    out.threshold = 6.0 * std::log(std::max<double>(2.0, static_cast<double>(n)));
    return out;
  }
  // Centred and scaled for conditioning: x = (h − mean h) / s.
  const Eigen::Vector3d centre = h_nT.rowwise().mean();
  const double scale = std::max(1.0, (h_nT.colwise() - centre).colwise().norm().maxCoeff());
  Eigen::MatrixXd a_sphere(n, 4), a_ellipsoid(n, 10);
  Eigen::VectorXd b(n);
  for (Eigen::Index k = 0; k < n; ++k) {
    const Eigen::Vector3d x = (h_nT.col(k) - centre) / scale;
    const double field = field_magnitude_nT[k] / scale;
    b[k] = field * field;
    // Sphere: |x|² − 2 x·d + c = |B|²  →  2 x·d − c = |x|² − |B|²  (unknowns d, c).
    a_sphere.row(k) << 2.0 * x[0], 2.0 * x[1], 2.0 * x[2], -1.0;
    // Ellipsoid: Σ M_ij x_i x_j − 2 x·v + c = |B|²  (unknowns M11 M22 M33 M12 M13 M23, v, c).
    a_ellipsoid.row(k) << x[0] * x[0], x[1] * x[1], x[2] * x[2], 2.0 * x[0] * x[1], 2.0 * x[0] * x[2],
        2.0 * x[1] * x[2], -2.0 * x[0], -2.0 * x[1], -2.0 * x[2], 1.0;
  }
  Eigen::VectorXd b_sphere(n);
  for (Eigen::Index k = 0; k < n; ++k) b_sphere[k] = ((h_nT.col(k) - centre) / scale).squaredNorm() - b[k];
  const Eigen::VectorXd r_sphere = a_sphere * a_sphere.colPivHouseholderQr().solve(b_sphere) - b_sphere;
  const Eigen::VectorXd theta = a_ellipsoid.colPivHouseholderQr().solve(b);
  const Eigen::VectorXd r_ellipsoid = a_ellipsoid * theta - b;
  const double rss_sphere = r_sphere.squaredNorm(), rss_ellipsoid = r_ellipsoid.squaredNorm();
  out.threshold = 6.0 * std::log(static_cast<double>(n));
  out.statistic = rss_ellipsoid > 0.0 ? static_cast<double>(n) * std::log(rss_sphere / rss_ellipsoid) : 0.0;
  // M is scale-free (x and |B| are both divided by s): its eigenvalues are 1/g² of the gains.
  Eigen::Matrix3d m;
  m << theta[0], theta[3], theta[4],  //
      theta[3], theta[1], theta[5],   //
      theta[4], theta[5], theta[2];
  const Eigen::Vector3d eigenvalues = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(m).eigenvalues();
  out.gain_departure = 0.0;
  for (int i = 0; i < 3; ++i)
    out.gain_departure = eigenvalues[i] > 0.0
                             ? std::max(out.gain_departure, std::abs(1.0 / std::sqrt(eigenvalues[i]) - 1.0))
                             : std::numeric_limits<double>::infinity();
  return out;
}

std::vector<RejectedSample> screen_gross_outliers(const Eigen::Matrix3Xd& h_nT,
                                                  const Eigen::VectorXd& field_magnitude_nT) {
  std::vector<RejectedSample> out;
  const Eigen::Index n = h_nT.cols();
  std::vector<double> excess;
  excess.reserve(static_cast<std::size_t>(n));
  for (Eigen::Index k = 0; k < n; ++k) excess.push_back(h_nT.col(k).norm() - field_magnitude_nT[k]);
  const double centre = median_of(excess);
  std::vector<double> deviation(excess.size());
  for (std::size_t k = 0; k < excess.size(); ++k) deviation[k] = std::abs(excess[k] - centre);
  const double robust_sigma = kMadToSigma * median_of(deviation);
  const double field = median_of(std::vector<double>(field_magnitude_nT.data(), field_magnitude_nT.data() + n));
  const double limit = std::max(10.0 * robust_sigma, 0.2 * field);
  for (Eigen::Index k = 0; k < n; ++k) {
    const auto i = static_cast<std::size_t>(k);
    if ((h_nT.col(k).array() == 0.0).all()) {
      out.push_back({i, "all three components exactly 0 (a telemetry fill value)"});
    } else if (deviation[i] > limit) {
      out.push_back({i, fmt::format("|h| = {:.0f} nT departs by {:.0f} nT from the session's |h| - |B_IGRF| "
                                    "(median {:.0f} nT, limit {:.0f} nT)",
                                    h_nT.col(k).norm(), excess[i] - centre, centre, limit)});
    }
  }
  return out;
}

std::vector<std::size_t> residual_outliers(const Eigen::Matrix3Xd& residual_nT, double k, double max_fraction) {
  const Eigen::Index n = residual_nT.cols();
  std::vector<double> norms(static_cast<std::size_t>(n));
  for (Eigen::Index j = 0; j < n; ++j) norms[static_cast<std::size_t>(j)] = residual_nT.col(j).norm();
  const double robust_sigma = median_of(norms) / kChi3Median;
  std::vector<std::size_t> out;
  if (!(robust_sigma > 0.0)) return out;
  for (std::size_t j = 0; j < norms.size(); ++j)
    if (norms[j] > k * robust_sigma) out.push_back(j);
  if (static_cast<double>(out.size()) > max_fraction * static_cast<double>(n)) out.clear();
  return out;
}

Reconstruction reconstruct(std::shared_ptr<const Environment> environment, const std::vector<double>& times_s,
                           const Eigen::Matrix3Xd& h_measured_nT, const IntegratorOptions& integrator,
                           const std::optional<InitialGuess>& initial, const ReconstructOptions& options) {
  const std::size_t n = times_s.size();
  if (h_measured_nT.cols() != static_cast<Eigen::Index>(n))
    throw InputError(fmt::format("reconstruct: {} measurement columns for {} times", h_measured_nT.cols(), n));
  if (!h_measured_nT.allFinite()) throw InputError("reconstruct: the measurements contain a non-finite value");
  if (options.max_search_rounds < 1) throw InputError(InputLocation{"", 0, "max_search_rounds"}, "must be >= 1");
  if (options.search_budget_s < 0.0) throw InputError(InputLocation{"", 0, "search budget"}, "must be >= 0 s");

  for (const BiasRegressor& r : options.bias_regressors)
    if (r.values.size() != n)
      throw InputError(fmt::format("bias regressor '{}' has {} values for {} samples", r.name, r.values.size(), n));
  Reconstruction out;
  std::vector<bool> gross(n, false);
  Eigen::VectorXd field(static_cast<Eigen::Index>(n));  // |B_IGRF| at every sample [nT]
  for (std::size_t k = 0; k < n; ++k) {
    Eigen::Vector3d r, b;
    environment->evaluate(times_s[k], r, b);
    field[static_cast<Eigen::Index>(k)] = b.norm();
  }
  if (options.screen_outliers) {
    out.rejected = screen_gross_outliers(h_measured_nT, field);
    for (const RejectedSample& r : out.rejected) gross[r.index] = true;
  }
  std::vector<std::size_t> used;
  for (std::size_t k = 0; k < n; ++k)
    if (!gross[k]) used.push_back(k);
  const std::size_t gross_count = out.rejected.size();
  if (used.size() < 10 && !initial)
    throw InputError(
        fmt::format("{} of {} samples are left after the outlier screening: too few for a search", used.size(), n));

  std::optional<Attempt> best;
  std::vector<Minimum> minima;  // where every search fit ended, for the ambiguity test
  auto consider = [&](Attempt a) {
    if (!best || better(a, *best)) best = std::move(a);
  };
  if (initial) {
    consider(
        fit_and_screen(environment, times_s, h_measured_nT, integrator, *initial, used, gross_count, options, false));
  } else {
    const Subset s = subset(times_s, h_measured_nT, used);
    Eigen::VectorXd used_field(static_cast<Eigen::Index>(used.size()));
    for (std::size_t k = 0; k < used.size(); ++k)
      used_field[static_cast<Eigen::Index>(k)] = field[static_cast<Eigen::Index>(used[k])];
    const MagnitudeCalibrationTest magnitudes = magnitude_calibration_test(s.h, used_field);
    const ForwardModelFactory factory = measurement_model_factory(environment, integrator);
    const auto start = Clock::now();
    double budget = options.search_budget_s;
    double last_round_s = 0.0;
    for (int round = 0; round < options.max_search_rounds; ++round) {
      if (round > 0) {
        if (budget == 0.0) budget = search_budget_for(out.rounds.front().seconds);
        // A round is started only when it can end within the budget (rounds grow: ×1.5 margin).
        if (seconds_since(start) + 1.5 * last_round_s > budget) break;
      }
      const auto round_start = Clock::now();
      SearchRound record;
      record.round = round;
      GlobalSearchOptions search;
      static_cast<GlobalSearchSettings&>(search) = schedule_of(options.search, round, record.schedule);
      record.seed = search.seed;
      search.fixed = options.fit.fixed;  // the search runs with S = I and no drift; the fits calibrate
      // Its long-window fits carry a calibration when one was asked for or the magnitudes call
      // for one (magnitude_calibration_test): with S = I, the 10-20 % scale errors of a real
      // magnetometer pull those fits into wrong basins as the window grows (SUCHAI-3, 15 min:
      // σ 1440 nT without, 428 nT with; docs/estimation.md §6).
      // (Not on the word of an earlier round's fit: at a wrong minimum a symmetric S absorbs part
      // of any misfit, so its criterion prefers one there even for data without a calibration —
      // measured on the trust case intermediate_axis_46dps.)
      Calibration continuation = options.calibration      ? *options.calibration
                                 : magnitudes.indicated() ? Calibration::kSymmetric
                                                          : Calibration::kNone;
      if (continuation == Calibration::kFull) continuation = Calibration::kSymmetric;  // the search keeps A free
      search.stage_calibration = continuation;
      search.stage_regressors = regressors_at(options.bias_regressors, used);
      if (continuation != Calibration::kNone)
        record.schedule += fmt::format(", continuation with a {} calibration", calibration_name(continuation));
      if (options.search.progress && round > 0) {
        search.progress = [&, round](const std::string& stage, double fraction) {
          options.search.progress(fmt::format("round {}: {}", round + 1, stage), fraction);
        };
      }
      const GlobalSearchResult found = global_search(*environment, s.t, s.h, factory, search);
      std::optional<Attempt> round_best;
      // The search's best, then (while the verdict is suspect) restarts from its other finalists.
      std::vector<InitialGuess> starts{found.guess};
      // With priors, the first round also searches with the parameters they name held at their means
      // (then freed under the priors by the fit): the data's best minimum far from a CAD inertia
      // need not be the posterior's, and a local fit from it does not reach the prior's basin
      // (SUCHAI-3's 10-min window: from λ 0.089 with λ, μ held at CAD the fit stops at 12 µT,
      // while the search holding them reaches the noise).
      if (round == 0 && !options.fit.priors.empty()) {
        GlobalSearchOptions held = search;
        held.progress = nullptr;
        for (const ParameterPrior& p : options.fit.priors)
          for (std::size_t i = 0; i < p.indices.size(); ++i)
            held.fixed.by_name[fit_parameter_names()[static_cast<std::size_t>(p.indices[i])]] =
                p.mean[static_cast<Eigen::Index>(i)];
        try {
          starts.insert(starts.begin() + 1, global_search(*environment, s.t, s.h, factory, held).guess);
        } catch (const InputError&) {
          // the means are not a physical inertia together (separate priors on lambda and mu)
        }
      }
      for (std::size_t f = 1; f < found.finalists.size() && f < 4; ++f) starts.push_back(found.finalists[f].guess);
      for (std::size_t k = 0; k < starts.size(); ++k) {
        if (k > 0 && round_best && !round_best->diagnostics.suspect &&
            !needs_confirmation(*round_best, options.policy) && (options.fit.priors.empty() || k > 1))
          break;
        Attempt a = fit_and_screen(environment, times_s, h_measured_nT, integrator, starts[k], used, gross_count,
                                   options, true);
        if (std::optional<Minimum> m = minimum_of(a)) minima.push_back(*m);
        if (!round_best || better(a, *round_best)) round_best = std::move(a);
      }
      last_round_s = seconds_since(round_start);
      record.seconds = last_round_s;
      record.sigma_nT = round_best->fit.sigma_nT;
      record.suspect = round_best->diagnostics.suspect;
      record.log = found.log;
      out.rounds.push_back(record);
      consider(std::move(*round_best));
      if (!best->diagnostics.suspect && !needs_confirmation(*best, options.policy)) break;
    }
    out.search_budget_s = budget == 0.0 ? search_budget_for(out.rounds.front().seconds) : budget;
    // Only behind a good verdict: a suspect fit is no answer to guard, and from a wrong minimum the
    // probes' fits run to their iteration caps (trust case sso_cubesat_20dps: over 600 s).
    const std::vector<InitialGuess> probes =
        best->diagnostics.suspect ? std::vector<InitialGuess>{} : valley_probes(best->fit, options.policy);
    for (const InitialGuess& probe : probes) {
      try {
        Attempt a =
            fit_and_screen(environment, times_s, h_measured_nT, integrator, probe, used, gross_count, options, true);
        if (std::optional<Minimum> m = minimum_of(a)) minima.push_back(*m);
        consider(std::move(a));
      } catch (const NumericalError&) {
        // a probe the model cannot integrate: the valley ends there
      }
    }
    if (const std::string why = ambiguity(*best, minima, options.policy); !why.empty()) {
      FitDiagnostics& d = best->diagnostics;
      d.reason = d.suspect ? d.reason + "; " + why : why;
      d.suspect = true;
    }
  }
  out.fit = std::move(best->fit);
  out.diagnostics = std::move(best->diagnostics);
  out.used = std::move(best->used);
  out.model = std::move(best->model);
  for (RejectedSample& r : best->rejected) out.rejected.push_back(std::move(r));
  std::sort(out.rejected.begin(), out.rejected.end(),
            [](const RejectedSample& a, const RejectedSample& b) { return a.index < b.index; });
  return out;
}

}  // namespace magrec
