// Diagnostics of a fit that do not trust the fit: is what was found the minimum, and does the
// model describe the data? (issue 13; docs/estimation.md, "Is the answer right?")
//
// A least-squares fit always returns *a* minimum with small formal errors. Whether it is the right
// one is judged here from two things the dynamic model does not influence:
//  - the measurement noise estimated from the data alone: in each run of evenly sampled data,
//    d-th order differences of a smooth signal vanish while white noise of variance σ² gives
//    differences of variance C(2d, d) σ². Per axis, the robust (MAD-based) estimates for
//    d = 1..16 fall while the signal is cancelled and level off at the noise; the estimate is the
//    median of the plateau's first five orders. The rotation is resolved when it turns by less
//    than ~70° between samples (then (2 sin(ωΔt/2))^d → 0 faster than the noise gain); otherwise
//    the estimates keep falling slowly, the value is an upper bound and `resolved` is false;
//  - the whiteness of the residuals in time order: lag-1 autocorrelation per axis and the
//    Ljung–Box portmanteau test over the three axes (χ² with 3L degrees of freedom).
// A wrong minimum leaves the signal's structure in the residuals: σ_fit far above the noise and
// lag-1 autocorrelation near 1. The verdict is "suspect" when σ_fit / σ_noise exceeds
// `max_sigma_ratio`, when the residuals are strongly correlated (lag-1 > `max_lag1`), when too
// many samples had to be rejected, when the fit did not converge, or when the data are too few
// for the noise to be measured (nothing then confirms the fit).
//
// Units: nT (device frame D), s since t1.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

namespace magrec {

struct FitResult;

// The model-free noise estimate of a series (3 x N, nT) sampled at `times_s`.
struct NoiseEstimate {
  std::array<double, 3> per_axis_nT{};    // NaN where no run is long enough
  double value_nT = 0.0;                  // √(mean of the per-axis variances)
  std::array<int, 3> difference_order{};  // the d chosen per axis
  bool resolved = true;                   // false: the lowest order won on some axis, the estimate may contain signal
  std::string method;                     // one line for the report
};
NoiseEstimate estimate_noise(const std::vector<double>& times_s, const Eigen::Matrix3Xd& h_nT);

struct DiagnosticsPolicy {
  double max_sigma_ratio = 1.5;         // σ_fit / σ_noise above this: suspect
  double max_lag1 = 0.5;                // any axis' lag-1 autocorrelation above this: suspect
  double max_rejected_fraction = 0.05;  // more samples rejected than this: suspect
  // Search-level tests (reconstruct()): another minimum within this Δχ² = ΔΦ/σ² of the best and
  // more than `ambiguity_separation_sigma` formal σ away from it in a model parameter makes the
  // answer ambiguous (suspect). Below `confirm_below_samples` samples the tests above have little
  // power against a wrong minimum (lag-1's standard error 1/√N > 0.05, the noise estimate's some
  // 10-30 %; a sweep session of 97 samples reached a wrong minimum at σ ratio 1.19, lag-1 0.39):
  // there a good verdict ends the search only when it is clear, the noise measured, σ ratio ≤
  // `confirm_max_sigma_ratio` and every lag-1 ≤ `confirm_lag1_standard_errors` / √N; otherwise
  // the search goes on as for a suspect fit (more rounds within the budget, every finalist).
  double ambiguity_delta_chi2 = 9.0;
  double ambiguity_separation_sigma = 5.0;
  std::size_t confirm_below_samples = 400;
  double confirm_max_sigma_ratio = 1.1;
  double confirm_lag1_standard_errors = 3.0;
  // Valley probes (reconstruct()): when two free parameters of the search's best, good fit correlate
  // beyond `probe_above_correlation`, its formal σ's describe a long thin valley where the
  // quadratic picture is least trustworthy. The fit is restarted `probe_sigma` σ along each side of
  // the `probe_directions` least determined directions (eigenvectors of the correlation matrix);
  // a lower Φ wins, a point within the ambiguity Δχ² counts as above (sweep session s009: the
  // search's minimum Δχ² 8.4 above the truth's, which a probe at +3 σ reaches).
  double probe_above_correlation = 0.99;
  double probe_sigma = 3.0;
  int probe_directions = 2;
};

struct FitDiagnostics {
  std::array<double, 3> residual_rms_nT{};
  std::array<double, 3> lag1_autocorrelation{};
  int whiteness_lags = 0;
  double whiteness_statistic = 0.0;  // Ljung–Box Q summed over the axes
  double whiteness_p_value = 1.0;    // P(χ²(3L) ≥ Q)
  NoiseEstimate noise;
  double sigma_ratio = 0.0;  // σ_fit / noise.value_nT (NaN when the noise is not estimated)
  int samples_rejected = 0;
  int samples_downweighted = 0;  // robust weight < 0.5
  // Half-angle [deg] of the cone the reconstructed ω_B sweeps (inertia_excitation.hpp), set by the
  // session pipeline; NaN when not computed.
  double omega_body_cone_deg = std::numeric_limits<double>::quiet_NaN();
  bool suspect = false;
  std::string reason;  // plain language, also when good
};

// `times_s`/`h_measured_nT` are the samples the fit used; `rejected` is the number excluded
// before or after it out of `rejected + N`.
FitDiagnostics diagnose_fit(const std::vector<double>& times_s, const Eigen::Matrix3Xd& h_measured_nT,
                            const FitResult& fit, int rejected = 0, const DiagnosticsPolicy& policy = {});

// Lag-1 autocorrelation of one residual component (mean removed), 0 for fewer than 3 values.
double lag1_autocorrelation(const Eigen::VectorXd& x);

}  // namespace magrec
