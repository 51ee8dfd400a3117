// Model-free noise estimate, residual whiteness and the good/suspect verdict of a fit
// (fit_diagnostics.hpp). Units: nT, s.
#include "magrec/estimate/fit_diagnostics.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <boost/math/special_functions/gamma.hpp>
#include <cmath>
#include <limits>

#include "magrec/core/robust_stats.hpp"
#include "magrec/estimate/fit.hpp"

namespace magrec {

namespace {

constexpr int kMaxDifferenceOrder = 16;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// MAD of a normal variable in units of its standard deviation.

// [begin, end) index ranges of evenly sampled runs: a run ends where the step changes by more than
// 1 % (a gap, a change of rate, a dropped sample).
std::vector<std::pair<Eigen::Index, Eigen::Index>> even_runs(const std::vector<double>& t) {
  std::vector<std::pair<Eigen::Index, Eigen::Index>> runs;
  const auto n = static_cast<Eigen::Index>(t.size());
  Eigen::Index begin = 0;
  while (begin < n) {
    Eigen::Index end = begin + 1;
    if (end < n) {
      const double dt = t[static_cast<std::size_t>(end)] - t[static_cast<std::size_t>(begin)];
      ++end;
      while (end < n) {
        const double step = t[static_cast<std::size_t>(end)] - t[static_cast<std::size_t>(end - 1)];
        if (std::abs(step - dt) > 0.01 * dt) break;
        ++end;
      }
    }
    runs.emplace_back(begin, end);
    begin = end;
  }
  return runs;
}

double binomial(int n, int k) {
  double c = 1.0;
  for (int i = 1; i <= k; ++i) c = c * (n - k + i) / i;
  return c;
}

// Robust σ of white noise from its d-th differences inside the even runs; NaN if too few.
double sigma_from_differences(const Eigen::VectorXd& x, const std::vector<std::pair<Eigen::Index, Eigen::Index>>& runs,
                              int d) {
  std::vector<double> diffs;
  std::vector<double> work;
  for (const auto& [begin, end] : runs) {
    if (end - begin <= d) continue;
    work.assign(x.data() + begin, x.data() + end);
    for (int order = 0; order < d; ++order) {
      for (std::size_t k = 0; k + 1 < work.size() - static_cast<std::size_t>(order); ++k)
        work[k] = work[k + 1] - work[k];
    }
    diffs.insert(diffs.end(), work.begin(), work.end() - d);
  }
  // High orders need long even runs: with randomly thinned sampling they may hold few values,
  // whose MAD would scatter by tens of %.
  if (diffs.size() < 50) return kNaN;
  const double centre = median_of(diffs);
  for (double& v : diffs) v = std::abs(v - centre);
  return kMadToSigma * median_of(diffs) / std::sqrt(binomial(2 * d, d));
}

double autocorrelation(const Eigen::VectorXd& centred, Eigen::Index lag, double variance_sum) {
  const Eigen::Index n = centred.size();
  if (n <= lag || !(variance_sum > 0.0)) return 0.0;
  return centred.head(n - lag).dot(centred.tail(n - lag)) / variance_sum;
}

}  // namespace

double lag1_autocorrelation(const Eigen::VectorXd& x) {
  if (x.size() < 3) return 0.0;
  const Eigen::VectorXd c = x.array() - x.mean();
  return autocorrelation(c, 1, c.squaredNorm());
}

NoiseEstimate estimate_noise(const std::vector<double>& times_s, const Eigen::Matrix3Xd& h_nT) {
  NoiseEstimate out;
  const auto runs = even_runs(times_s);
  double variance_sum = 0.0;
  int axes = 0;
  for (int i = 0; i < 3; ++i) {
    const Eigen::VectorXd x = h_nT.row(i).transpose();
    std::array<double, kMaxDifferenceOrder + 1> by_order{};
    double lowest = kNaN;
    for (int d = 1; d <= kMaxDifferenceOrder; ++d) {
      by_order[static_cast<std::size_t>(d)] = sigma_from_differences(x, runs, d);
      if (std::isfinite(by_order[static_cast<std::size_t>(d)]) && !(by_order[static_cast<std::size_t>(d)] >= lowest))
        lowest = by_order[static_cast<std::size_t>(d)];
    }
    // The plateau: from the first order within 5 % of the lowest, the median of up to five orders
    // (the single lowest is biased low by the choice; each order alone scatters by a few %).
    double best = kNaN;
    int best_d = 0;
    if (std::isfinite(lowest)) {
      for (int d = 1; d <= kMaxDifferenceOrder && best_d == 0; ++d)
        if (by_order[static_cast<std::size_t>(d)] <= 1.05 * lowest) best_d = d;
      std::vector<double> plateau;
      for (int d = best_d; d <= std::min(best_d + 4, kMaxDifferenceOrder); ++d)
        if (std::isfinite(by_order[static_cast<std::size_t>(d)]))
          plateau.push_back(by_order[static_cast<std::size_t>(d)]);
      best = median_of(plateau);
      // An unresolved rotation keeps shrinking slowly with the order instead of levelling off.
      const double tail_12 = by_order[12], tail_16 = by_order[16];
      if (std::isfinite(tail_12) && std::isfinite(tail_16) && tail_12 > 1.1 * tail_16) out.resolved = false;
    }
    out.per_axis_nT[static_cast<std::size_t>(i)] = best;
    out.difference_order[static_cast<std::size_t>(i)] = best_d;
    if (std::isfinite(best)) {
      variance_sum += best * best;
      ++axes;
    }
  }
  out.value_nT = axes == 3 ? std::sqrt(variance_sum / 3.0) : kNaN;
  if (axes < 3) out.resolved = false;
  out.method = fmt::format(
      "robust (MAD) scale of the d-th differences of the data in evenly sampled runs, d = 1..{}: median of "
      "five orders from the first within 5 % of the lowest (first d = {}, {}, {})",
      kMaxDifferenceOrder, out.difference_order[0], out.difference_order[1], out.difference_order[2]);
  return out;
}

FitDiagnostics diagnose_fit(const std::vector<double>& times_s, const Eigen::Matrix3Xd& h_measured_nT,
                            const FitResult& fit, int rejected, const DiagnosticsPolicy& policy) {
  FitDiagnostics d;
  const Eigen::Matrix3Xd& e = fit.residual_nT;
  const Eigen::Index n = e.cols();
  const int lags = static_cast<int>(std::clamp<Eigen::Index>(n / 10, 1, 20));
  d.whiteness_lags = lags;
  double q = 0.0;
  for (int i = 0; i < 3; ++i) {
    const Eigen::VectorXd x = e.row(i).transpose();
    d.residual_rms_nT[static_cast<std::size_t>(i)] = n > 0 ? std::sqrt(x.squaredNorm() / static_cast<double>(n)) : 0.0;
    const Eigen::VectorXd c = x.array() - (n > 0 ? x.mean() : 0.0);
    const double v = c.squaredNorm();
    d.lag1_autocorrelation[static_cast<std::size_t>(i)] = n >= 3 ? autocorrelation(c, 1, v) : 0.0;
    for (int k = 1; k <= lags && k < n; ++k) {
      const double r = autocorrelation(c, k, v);
      q += static_cast<double>(n) * static_cast<double>(n + 2) * r * r / static_cast<double>(n - k);
    }
  }
  d.whiteness_statistic = q;
  d.whiteness_p_value = boost::math::gamma_q(1.5 * lags, 0.5 * q);
  d.noise = estimate_noise(times_s, h_measured_nT);
  // The fitted rate: more than ~70° per sample is not resolved by the sampling either.
  if (times_s.size() >= 2) {
    std::vector<double> steps;
    for (std::size_t k = 1; k < times_s.size(); ++k) steps.push_back(times_s[k] - times_s[k - 1]);
    if (fit.initial_state.omega_body_rad_s.norm() * median_of(steps) > 1.2) d.noise.resolved = false;
  }
  d.sigma_ratio = std::isfinite(d.noise.value_nT) && d.noise.value_nT > 0.0 ? fit.sigma_nT / d.noise.value_nT : kNaN;
  d.samples_rejected = rejected;
  for (Eigen::Index k = 0; k < fit.weights.size(); ++k) d.samples_downweighted += fit.weights[k] < 0.5 ? 1 : 0;

  const double max_lag1 = *std::max_element(d.lag1_autocorrelation.begin(), d.lag1_autocorrelation.end());
  std::vector<std::string> problems;
  if (!fit.converged) problems.push_back("the fit did not converge");
  if (!std::isfinite(d.noise.value_nT)) {
    // Fewer than ~60 evenly sampled values: nothing independent of the model to check it against,
    // and with so few data neighbouring minima are close in Φ.
    problems.push_back(
        fmt::format("the noise cannot be measured from so few evenly sampled data (N = {}), so "
                    "nothing independent of the model confirms the fit",
                    n));
  }
  if (fit.free[kLambda] || fit.free[kMu]) {
    // On an edge of the physical domain (a rod or a flat plate) the minimum is a constrained one:
    // the formal σ's, of every parameter correlated with λ, μ, do not hold there.
    const double mu = fit.parameters.mu, k3 = fit.parameters.lambda * (1.0 - mu) - 1.0;
    constexpr double kEdge = 1e-4;
    if (std::abs(mu) > 1.0 - kEdge || std::abs(k3) > 1.0 - kEdge) {
      problems.push_back(
          fmt::format("the inertia ratios ran to the edge of the physical domain (lambda {:.4g}, mu "
                      "{:.4g}: a moment equals the sum of the other two), where the formal sigmas do "
                      "not hold; the data do not determine the inertia: fix lambda, mu (e.g. from a "
                      "CAD model) or give a longer session",
                      fit.parameters.lambda, mu));
    }
  }
  if (fit.calibration.mode != Calibration::kNone) {
    if (const std::string why = implausible_calibration(fit.calibration.matrix); !why.empty()) problems.push_back(why);
  }
  const bool ratio_high = std::isfinite(d.sigma_ratio) && d.sigma_ratio > policy.max_sigma_ratio;
  if (ratio_high) {
    problems.push_back(
        fmt::format("the residuals are {:.2f} times the noise measured from the data themselves "
                    "(sigma {:.1f} nT against {:.1f} nT)",
                    d.sigma_ratio, fit.sigma_nT, d.noise.value_nT));
  }
  if (max_lag1 > policy.max_lag1) {
    problems.push_back(
        fmt::format("the residuals are correlated in time (lag-1 autocorrelation up to {:.2f}, "
                    "about 0 for a fit down to white noise)",
                    max_lag1));
  }
  const double total = static_cast<double>(rejected + n);
  if (total > 0 && rejected > policy.max_rejected_fraction * total) {
    problems.push_back(fmt::format("{} of {} samples ({:.1f} %) were rejected as outliers", rejected,
                                   static_cast<long>(total), 100.0 * rejected / total));
  }
  d.suspect = !problems.empty();
  if (d.suspect) {
    std::string text = problems.front();
    for (std::size_t k = 1; k < problems.size(); ++k) text += (k + 1 == problems.size() ? " and " : ", ") + problems[k];
    if (ratio_high || max_lag1 > policy.max_lag1) {
      text +=
          ": the fitted motion does not follow the data (a wrong minimum, or a model that cannot describe this "
          "sensor)";
    }
    d.reason = text;
  } else {
    const std::string noise_part =
        d.noise.resolved && std::isfinite(d.sigma_ratio)
            ? fmt::format(
                  "residuals at the noise level measured from the data (sigma {:.1f} nT against {:.1f} nT, "
                  "ratio {:.2f})",
                  fit.sigma_nT, d.noise.value_nT, d.sigma_ratio)
            : std::string(
                  "the noise could not be measured from the data alone (the sampling does not resolve the "
                  "rotation), so the fit is judged by the whiteness of its residuals only");
    d.reason =
        fmt::format("{}; residuals uncorrelated in time (lag-1 autocorrelation at most {:.2f})", noise_part, max_lag1);
  }
  return d;
}

}  // namespace magrec
