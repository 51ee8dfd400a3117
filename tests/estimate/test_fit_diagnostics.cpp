// The fit's self-checks (issue 13): the model-free noise estimate against the known σ of
// synthetic noise on signals the differences must cancel, the lag-1 autocorrelation against an
// AR(1) process of known coefficient, the Ljung-Box p-value against the χ² table, the verdict of
// a white and of a structured residual, and the outlier screens (a spike, a zero row, residual
// outliers) finding exactly the planted samples. Units: nT, s.
#include <cmath>
#include <numbers>
#include <random>

#include <gtest/gtest.h>

#include "magrec/estimate/fit.hpp"
#include "magrec/estimate/fit_diagnostics.hpp"
#include "magrec/estimate/reconstruct.hpp"

namespace magrec {
namespace {

// A rotating field of ~40 000 nT with a hard-iron bias and a slow orbital trend, turning
// `turn_fraction` of a revolution per sample, plus white noise of `sigma_nT`.
Eigen::Matrix3Xd rotating_field(const std::vector<double>& t, double turn_fraction, double sigma_nT,
                                std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma_nT);
  const double w = 2.0 * std::numbers::pi * turn_fraction;  // rad per second at 1-s sampling
  Eigen::Matrix3Xd h(3, static_cast<Eigen::Index>(t.size()));
  for (std::size_t k = 0; k < t.size(); ++k) {
    const double a = w * t[k], orbit = 2.0 * std::numbers::pi * t[k] / 5640.0;
    const Eigen::Index c = static_cast<Eigen::Index>(k);
    h(0, c) = 30000.0 * std::cos(a) + 8000.0 * std::sin(orbit) + 50000.0 + noise(rng);
    h(1, c) = 30000.0 * std::sin(a) * std::cos(0.3 * orbit) - 12000.0 + noise(rng);
    h(2, c) = 25000.0 * std::cos(orbit) + 5000.0 * std::sin(a) + noise(rng);
  }
  return h;
}

std::vector<double> even_times(int n, double dt) {
  std::vector<double> t;
  for (int k = 0; k < n; ++k) t.push_back(k * dt);
  return t;
}

TEST(NoiseEstimate, RecoversTheNoiseUnderARotatingFieldSampledSixTimesPerTurn) {
  const std::vector<double> t = even_times(5000, 1.0);
  // 56 deg/s at 1 Hz (SUCHAI-3's spin): 0.156 turn per sample.
  const NoiseEstimate e = estimate_noise(t, rotating_field(t, 56.0 / 360.0, 280.0, 1));
  // One axis alone scatters by ~4 % (high-order differences are strongly correlated: few
  // independent values); the three together by ~2.5 %.
  for (int i = 0; i < 3; ++i)
    EXPECT_NEAR(e.per_axis_nT[static_cast<std::size_t>(i)], 280.0, 0.09 * 280.0) << "axis " << i;
  EXPECT_NEAR(e.value_nT, 280.0, 0.05 * 280.0);
  EXPECT_TRUE(e.resolved);
}

TEST(NoiseEstimate, IsUnaffectedByGapsAndRateChanges) {
  std::vector<double> t;
  for (int k = 0; k < 600; ++k) t.push_back(2.0 * k);           // 2-s sampling
  for (int k = 0; k < 600; ++k) t.push_back(1500.0 + 2.0 * k);  // a 300-s gap
  for (int k = 0; k < 900; ++k) t.push_back(3000.0 + 1.0 * k);  // then 1-s sampling
  const NoiseEstimate e = estimate_noise(t, rotating_field(t, 0.02, 100.0, 2));
  EXPECT_NEAR(e.value_nT, 100.0, 6.0);
}

TEST(NoiseEstimate, SaysWhenTheSamplingDoesNotResolveTheRotation) {
  const std::vector<double> t = even_times(2000, 1.0);
  // 0.4 turn (144°) per sample: differences amplify the signal.
  const NoiseEstimate e = estimate_noise(t, rotating_field(t, 0.4, 50.0, 3));
  EXPECT_FALSE(e.resolved);
  EXPECT_GT(e.value_nT, 1000.0);  // an upper bound only: it holds the signal
}

TEST(Lag1Autocorrelation, MatchesTheCoefficientOfAnAR1Process) {
  std::mt19937_64 rng(4);
  std::normal_distribution<double> g(0.0, 1.0);
  const int n = 20000;
  Eigen::VectorXd white(n), ar(n);
  double x = 0.0;
  for (int k = 0; k < n; ++k) {
    white[k] = g(rng);
    x = 0.8 * x + g(rng);
    ar[k] = x;
  }
  // Standard error of the estimate: √((1 − φ²)/n) = 0.0042 for φ = 0.8, 1/√n = 0.007 for white.
  EXPECT_NEAR(lag1_autocorrelation(ar), 0.8, 0.02);
  EXPECT_NEAR(lag1_autocorrelation(white), 0.0, 0.03);
}

// A FitResult whose residuals are `e` and σ the RMS (the diagnostics read nothing else).
FitResult result_with_residuals(const Eigen::Matrix3Xd& e) {
  FitResult r;
  r.residual_nT = e;
  r.weights = Eigen::VectorXd::Ones(e.cols());
  r.sigma_nT = std::sqrt(e.squaredNorm() / (3.0 * static_cast<double>(e.cols()) - 17.0));
  r.converged = true;
  return r;
}

TEST(FitDiagnostics, WhiteResidualsAtTheNoiseAreGood) {
  const std::vector<double> t = even_times(3000, 1.0);
  const Eigen::Matrix3Xd data = rotating_field(t, 0.05, 200.0, 5);
  std::mt19937_64 rng(6);
  std::normal_distribution<double> g(0.0, 200.0);
  Eigen::Matrix3Xd e(3, 3000);
  for (Eigen::Index k = 0; k < e.cols(); ++k) e.col(k) = Eigen::Vector3d(g(rng), g(rng), g(rng));
  const FitDiagnostics d = diagnose_fit(t, data, result_with_residuals(e));
  EXPECT_FALSE(d.suspect) << d.reason;
  EXPECT_NEAR(d.sigma_ratio, 1.0, 0.08);
  for (double r : d.lag1_autocorrelation) EXPECT_LT(std::abs(r), 0.06);
  EXPECT_GT(d.whiteness_p_value, 1e-4);
  EXPECT_EQ(d.whiteness_lags, 20);
  for (double rms : d.residual_rms_nT) EXPECT_NEAR(rms, 200.0, 10.0);
}

TEST(FitDiagnostics, ResidualsThatHoldTheSignalAreSuspectAndSaySo) {
  const std::vector<double> t = even_times(3000, 1.0);
  const Eigen::Matrix3Xd data = rotating_field(t, 0.05, 200.0, 7);
  // A wrong minimum: the residual is a smooth part of the signal (here a slow beat) plus the noise.
  Eigen::Matrix3Xd e = data - rotating_field(t, 0.0505, 0.0, 8);
  e.colwise() -= e.rowwise().mean();
  const FitDiagnostics d = diagnose_fit(t, data, result_with_residuals(e));
  EXPECT_TRUE(d.suspect);
  EXPECT_GT(d.sigma_ratio, 10.0);
  EXPECT_GT(*std::max_element(d.lag1_autocorrelation.begin(), d.lag1_autocorrelation.end()), 0.9);
  EXPECT_LT(d.whiteness_p_value, 1e-12);
  EXPECT_NE(d.reason.find("noise measured from the data"), std::string::npos) << d.reason;
  EXPECT_NE(d.reason.find("correlated in time"), std::string::npos) << d.reason;
}

TEST(FitDiagnostics, TooManyRejectedSamplesOrNoConvergenceAreSuspect) {
  const std::vector<double> t = even_times(400, 1.0);
  const Eigen::Matrix3Xd data = rotating_field(t, 0.05, 100.0, 9);
  std::mt19937_64 rng(10);
  std::normal_distribution<double> g(0.0, 100.0);
  Eigen::Matrix3Xd e(3, 400);
  for (Eigen::Index k = 0; k < e.cols(); ++k) e.col(k) = Eigen::Vector3d(g(rng), g(rng), g(rng));
  FitResult r = result_with_residuals(e);
  EXPECT_FALSE(diagnose_fit(t, data, r, 20).suspect);  // 20 of 420 = 4.8 %
  const FitDiagnostics many = diagnose_fit(t, data, r, 22);
  EXPECT_TRUE(many.suspect);
  EXPECT_NE(many.reason.find("rejected as outliers"), std::string::npos) << many.reason;
  r.converged = false;
  EXPECT_TRUE(diagnose_fit(t, data, r).suspect);
}

TEST(FitDiagnostics, TooFewDataToMeasureTheNoiseAreSuspect) {
  // 16 samples (the sweep's data-starved session): white residuals prove nothing then.
  const std::vector<double> t = even_times(16, 46.0);
  const Eigen::Matrix3Xd data = rotating_field(t, 0.001, 200.0, 15);
  std::mt19937_64 rng(16);
  std::normal_distribution<double> g(0.0, 200.0);
  Eigen::Matrix3Xd e(3, 16);
  for (Eigen::Index k = 0; k < e.cols(); ++k) e.col(k) = Eigen::Vector3d(g(rng), g(rng), g(rng));
  FitResult r = result_with_residuals(e);
  r.sigma_nT = 200.0;
  const FitDiagnostics d = diagnose_fit(t, data, r);
  EXPECT_FALSE(std::isfinite(d.noise.value_nT));
  EXPECT_TRUE(d.suspect);
  EXPECT_NE(d.reason.find("cannot be measured"), std::string::npos) << d.reason;
}

TEST(FitDiagnostics, InertiaOnTheEdgeOfThePhysicalDomainIsSuspect) {
  const std::vector<double> t = even_times(400, 1.0);
  const Eigen::Matrix3Xd data = rotating_field(t, 0.05, 100.0, 17);
  std::mt19937_64 rng(18);
  std::normal_distribution<double> g(0.0, 100.0);
  Eigen::Matrix3Xd e(3, 400);
  for (Eigen::Index k = 0; k < e.cols(); ++k) e.col(k) = Eigen::Vector3d(g(rng), g(rng), g(rng));
  FitResult r = result_with_residuals(e);
  r.free[kLambda] = r.free[kMu] = true;
  r.parameters.lambda = 0.38;
  r.parameters.mu = 1.0 - 1e-6;  // the sweep's session s015: mu at its bound, alpha 5 sigma off
  const FitDiagnostics d = diagnose_fit(t, data, r);
  EXPECT_TRUE(d.suspect);
  EXPECT_NE(d.reason.find("edge of the physical domain"), std::string::npos) << d.reason;
  r.parameters.mu = 0.5;
  r.parameters.lambda = 4.0 - 1e-6;  // k3 = lambda (1 - mu) - 1 = 1: I1 = I2 + I3
  EXPECT_TRUE(diagnose_fit(t, data, r).suspect);
  r.parameters.lambda = 3.0;
  EXPECT_FALSE(diagnose_fit(t, data, r).suspect);
  r.free[kLambda] = r.free[kMu] = false;  // fixed there by the user: their choice
  r.parameters.mu = 1.0;
  EXPECT_FALSE(diagnose_fit(t, data, r).suspect);
}

TEST(FitDiagnostics, LjungBoxPValueFollowsTheChiSquareTable) {
  // Q is n(n+2) Σ ρ_k²/(n−k) over 20 lags and 3 axes: χ²(60). The tabulated 95 % point of χ²(60)
  // is 79.082; build residuals whose only correlation is a planted lag-1 term and compare the
  // p-value computed from the reported statistic with the table's tail at that point.
  const std::vector<double> t = even_times(2000, 1.0);
  const Eigen::Matrix3Xd data = rotating_field(t, 0.05, 100.0, 11);
  std::mt19937_64 rng(12);
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::Matrix3Xd e(3, 2000);
  for (Eigen::Index k = 0; k < e.cols(); ++k) e.col(k) = Eigen::Vector3d(g(rng), g(rng), g(rng));
  const FitDiagnostics d = diagnose_fit(t, data, result_with_residuals(e));
  ASSERT_EQ(d.whiteness_lags, 20);
  // Monotone in Q and equal to 0.05 at the table's point: check the two sides.
  if (d.whiteness_statistic < 79.082) EXPECT_GT(d.whiteness_p_value, 0.05);
  else EXPECT_LT(d.whiteness_p_value, 0.05);
  // Mean of χ²(60) is 60 with σ = √120 ≈ 11: white noise stays within 5 σ.
  EXPECT_NEAR(d.whiteness_statistic, 60.0, 55.0);
}

TEST(OutlierScreen, FindsTheSpikeAndTheZeroRowAndNothingElse) {
  const std::vector<double> t = even_times(720, 5.0);
  Eigen::Matrix3Xd h = rotating_field(t, 0.01, 100.0, 13);
  Eigen::VectorXd field(720);
  for (Eigen::Index k = 0; k < 720; ++k)
    field[k] = 45000.0 + 5000.0 * std::sin(2.0 * std::numbers::pi * t[static_cast<std::size_t>(k)] / 5640.0);
  h.col(100) = Eigen::Vector3d(1e6, 0.0, 0.0);
  h.col(500).setZero();
  const std::vector<RejectedSample> out = screen_gross_outliers(h, field);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].index, 100u);
  EXPECT_EQ(out[1].index, 500u);
  EXPECT_NE(out[1].reason.find("exactly 0"), std::string::npos);
}

TEST(OutlierScreen, ResidualOutliersBeyondSixRobustSigma) {
  std::mt19937_64 rng(14);
  std::normal_distribution<double> g(0.0, 100.0);
  Eigen::Matrix3Xd e(3, 5000);
  for (Eigen::Index k = 0; k < e.cols(); ++k) e.col(k) = Eigen::Vector3d(g(rng), g(rng), g(rng));
  e.col(17) += Eigen::Vector3d(2000.0, 0.0, 0.0);
  e.col(4000) += Eigen::Vector3d(0.0, -1500.0, 900.0);
  const std::vector<std::size_t> out = residual_outliers(e, 6.0, 0.05);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0], 17u);
  EXPECT_EQ(out[1], 4000u);
  // A residual that is mostly structure (10 % of the samples far out) is not "outliers".
  for (Eigen::Index k = 0; k < 500; ++k) e.col(k * 10) += Eigen::Vector3d(5000.0, 0.0, 0.0);
  EXPECT_TRUE(residual_outliers(e, 6.0, 0.05).empty());
}

}  // namespace
}  // namespace magrec

namespace magrec {
namespace {

TEST(CalibrationPlausibility, AMagnetometerCorrectionPassesAReflectionOrAFactorTwoDoNot) {
  EXPECT_EQ(implausible_calibration(Eigen::Matrix3d::Identity()), "");
  Eigen::Matrix3d cubesat;  // scale and soft iron up to 14 % (the SUCHAI-3 authors' calibration)
  cubesat << 1.14, 0.05, -0.03, 0.05, 0.92, 0.02, -0.03, 0.02, 1.06;
  EXPECT_EQ(implausible_calibration(cubesat), "");
  Eigen::Matrix3d reflected;  // trust case (a)'s wrong minimum reached the noise with this S
  reflected << -0.9717, -0.2367, -0.0118, -0.2367, 0.9696, -0.0014, -0.0118, -0.0014, 1.0009;
  EXPECT_NE(implausible_calibration(reflected).find("not a magnetometer's"), std::string::npos);
  EXPECT_NE(implausible_calibration(Eigen::Matrix3d::Identity() * 2.0), "");
}

}  // namespace
}  // namespace magrec
