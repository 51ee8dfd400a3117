// reconstruct(): the whole estimation of one session, as the CLI and other programs run it
// (issue 13): gross outliers screened out, the global search (or a given start), the local fit,
// residual outliers rejected and refitted, the diagnostics and verdict of fit_diagnostics.hpp,
// and, while the verdict is "suspect", an escalating search (other seeds, more rate and attitude
// candidates, other window schedules, restarts from every finalist) within a time budget.
//
// The best solution is the one with a "good" verdict, else the lowest σ. Every round's seed and
// schedule is recorded, so that a result can be reproduced with `max_search_rounds`; the budget
// only decides how many rounds are tried while the verdict stays suspect.
//
// Units: s since the environment's t1, nT (device frame D).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "magrec/dynamics/measurement_model.hpp"
#include "magrec/environment/environment.hpp"
#include "magrec/estimate/fit.hpp"
#include "magrec/estimate/fit_diagnostics.hpp"
#include "magrec/estimate/global_search.hpp"

namespace magrec {

struct ReconstructOptions {
  FitOptions fit;  // of the final fit; its `fixed` set also constrains the search
  // The magnetometer calibration of the fits: a mode, or nullopt for the default rule
  // (fit_choosing_calibration). The global search runs with S = I and no drift but for its
  // last-level continuation fits (a symmetric S when asked for or indicated, docs/estimation.md §6).
  std::optional<Calibration> calibration;
  // Series the bias follows linearly (linear_terms.hpp), one value per input sample (subset with
  // the samples the fits use). The search's last-level continuation fits and the fits after it
  // use them.
  std::vector<BiasRegressor> bias_regressors;
  GlobalSearchSettings search;          // round 0 of the search (later rounds widen its policy)
  double search_budget_s = 0.0;         // wall time for the escalation; 0: automatic (budget_for())
  int max_search_rounds = 8;            // rounds of the search at most (round 0 included)
  bool screen_outliers = true;          // gross outliers before, residual outliers after the fit
  double residual_outlier_sigma = 6.0;  // |r_n| beyond this many robust σ (χ, 3 d.o.f.) is rejected
  DiagnosticsPolicy policy;
};

// The automatic budget for a session whose first search round took `first_round_s`: ten such
// rounds, at least 60 s, at most 15 min.
double search_budget_for(double first_round_s);

struct RejectedSample {
  std::size_t index = 0;  // into the input samples
  std::string reason;
};

struct SearchRound {
  int round = 0;
  std::uint64_t seed = 0;
  std::string schedule;  // what was changed from round 0
  double seconds = 0.0;  // wall time of the round (search + fits)
  double sigma_nT = 0.0;
  bool suspect = true;
  std::vector<std::string> log;  // the search's stages (GlobalSearchResult::log)
};

struct Reconstruction {
  FitResult fit;
  FitDiagnostics diagnostics;
  std::vector<std::size_t> used;            // input indices of the samples of the fit, increasing
  std::vector<RejectedSample> rejected;     // input indices excluded, with the reason
  std::vector<SearchRound> rounds;          // empty when started from a given guess
  double search_budget_s = 0.0;             // the budget in force (0 without a search)
  std::unique_ptr<MeasurementModel> model;  // on the times of `used`
};

// The gross outliers of a session, before any fit: rows that are exactly (0, 0, 0), and samples
// whose magnitude departs from the robust centre of |h| − |B_IGRF| by more than
// max(10 robust σ, 20 % of the median |B_IGRF|). `field_magnitude_nT` is |B_IGRF| per sample.
std::vector<RejectedSample> screen_gross_outliers(const Eigen::Matrix3Xd& h_nT,
                                                  const Eigen::VectorXd& field_magnitude_nT);

// The attitude-independent test of a magnetometer calibration: does an ellipsoid
// (h − Δ)ᵀ M (h − Δ) = |B|² (M symmetric: a symmetric S with M = S⁻ᵀ S⁻¹, 10 linear unknowns)
// explain the measured magnitudes better than a sphere |h − Δ|² = |B|² (4)? Both are solved
// linearly (Δ and the constant as free unknowns); `statistic` = N ln(RSS_sphere/RSS_ellipsoid)
// against `threshold` = 6 ln N (Bayesian information criterion for the 6 extra unknowns), RSS in
// nT⁴. Used before the first search round: when it holds, the search's long-window fits carry a
// symmetric calibration from the start. NaN statistic for fewer than 30 samples.
// The statistic alone grows with N on data without a calibration: the noise is in the regressors
// (h) too, and the ellipsoid's least squares leans ~0.1 % off the sphere (measured: 400 at
// N = 200 000 against the threshold 73, at 300 nT). So a calibration is also asked to matter:
// `gain_departure`, the largest |g − 1| of the ellipsoid's gains g (M's eigenvalues are 1/g²;
// infinite when M is not positive definite), above kMinGainDeparture.
struct MagnitudeCalibrationTest {
  // Gains within 1 % of 1 do not pull the search's long-window fits out of their basin; the 10–20 %
  // of a real CubeSat magnetometer do (SUCHAI-3, docs/estimation.md §6).
  static constexpr double kMinGainDeparture = 0.01;
  double statistic = 0.0;
  double threshold = 0.0;
  double gain_departure = 0.0;
  bool indicated() const { return statistic > threshold && gain_departure > kMinGainDeparture; }
};
MagnitudeCalibrationTest magnitude_calibration_test(const Eigen::Matrix3Xd& h_nT,
                                                    const Eigen::VectorXd& field_magnitude_nT);

// Residual outliers: |r_n| above `k` robust σ (σ = median |r_n| / 1.5382, the median of a χ with 3
// degrees of freedom). Empty when more than `max_fraction` of the samples would be rejected
// (then the fit, not the data, is wrong).
std::vector<std::size_t> residual_outliers(const Eigen::Matrix3Xd& residual_nT, double k, double max_fraction);

// The regressors' values at the samples `used` (indices into the regressors' samples).
std::vector<BiasRegressor> regressors_at(const std::vector<BiasRegressor>& all, const std::vector<std::size_t>& used);

// Throws InputError if `initial` is given but unusable; NumericalError if nothing can be evaluated.
Reconstruction reconstruct(std::shared_ptr<const Environment> environment, const std::vector<double>& times_s,
                           const Eigen::Matrix3Xd& h_measured_nT, const IntegratorOptions& integrator,
                           const std::optional<InitialGuess>& initial, const ReconstructOptions& options);

}  // namespace magrec
