// Bias regressors in the fit (linear_terms.hpp, issue 14 item 5): the elimination with regressor
// columns against explicit weighted least squares written out here; recovery of known
// coefficients of a sun-current-like series and an eclipse-like step within 3σ on the dynamic
// example geometry (SGP4 + IGRF), with the residual σ at the noise, and far above it when the
// regressors are left out; the profile of Φ in one coefficient against its formal σ.
// Units: nT (D), s since t1; coefficients nT per unit of the series.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <cmath>
#include <numbers>

#include "example_session.hpp"
#include "magrec/core/error.hpp"
#include "magrec/estimate/fit.hpp"
#include "magrec/estimate/linear_terms.hpp"

namespace magrec {
namespace {

// A solar-array-current-like series (mA): a clipped sinusoid of the orbit, 0 in shadow.
double sun_current_mA(double t_s) {
  return std::max(0.0, 120.0 * std::sin(2.0 * std::numbers::pi * t_s / 5700.0 + 0.4));
}
// An eclipse-like step: 1 from t = 1900 s on (a short linear penumbra of 8 s).
double eclipse_step(double t_s) { return std::clamp((t_s - 1900.0) / 8.0, 0.0, 1.0); }

const Eigen::Vector3d kSunCoefficient(35.0, -12.0, -56.0);  // nT per mA
const Eigen::Vector3d kStep(2500.0, -1200.0, 4700.0);       // nT

std::vector<BiasRegressor> regressors_at(const std::vector<double>& t) {
  BiasRegressor sun{"sun", "mA", {}}, step{"eclipse", "1", {}};
  for (double ti : t) {
    sun.values.push_back(sun_current_mA(ti));
    step.values.push_back(eclipse_step(ti));
  }
  return {sun, step};
}

TEST(BiasRegressors, EliminationEqualsExplicitWeightedLeastSquares) {
  const int n = 80;
  std::vector<double> t;
  for (int k = 0; k < n; ++k) t.push_back(40.0 * k);
  Eigen::Matrix3Xd g(3, n), h(3, n);
  Eigen::VectorXd w(n);
  for (int k = 0; k < n; ++k) {
    g.col(k) << 3e4 * std::cos(0.1 * k), 2e4 * std::sin(0.13 * k), -1e4 + 50.0 * k;
    w[k] = 0.4 + 0.6 * std::abs(std::cos(0.29 * k));
    // h = g + Δ + Δ' t + k_sun sun(t) + k_step step(t) + a small deterministic misfit
    h.col(k) = g.col(k) + Eigen::Vector3d(1e5, -6e4, 3e4) + Eigen::Vector3d(0.8, -1.5, 0.4) * t[k] +
               kSunCoefficient * sun_current_mA(t[k]) + kStep * eclipse_step(t[k]) +
               Eigen::Vector3d(30.0 * std::sin(1.7 * k), 20.0 * std::cos(2.3 * k), 25.0 * std::sin(0.7 * k + 1));
  }
  const std::vector<BiasRegressor> regressors = regressors_at(t);
  // Design written out: 3 bias, 3 drift, 3 sun, 3 step columns (rows 3n+i).
  Eigen::MatrixXd x = Eigen::MatrixXd::Zero(3 * n, 12);
  for (int k = 0; k < n; ++k)
    for (int i = 0; i < 3; ++i) {
      x(3 * k + i, i) = 1.0;
      x(3 * k + i, 3 + i) = t[static_cast<std::size_t>(k)];
      x(3 * k + i, 6 + i) = regressors[0].values[static_cast<std::size_t>(k)];
      x(3 * k + i, 9 + i) = regressors[1].values[static_cast<std::size_t>(k)];
    }
  const Eigen::Matrix3Xd y = h - g;
  const Eigen::VectorXd flat = Eigen::Map<const Eigen::VectorXd>(y.data(), y.size());
  Eigen::VectorXd w3(3 * n);
  for (int k = 0; k < n; ++k) w3.segment<3>(3 * k).setConstant(w[k]);
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(x.transpose() * w3.asDiagonal() * x);
  const Eigen::VectorXd c = ldlt.solve(x.transpose() * w3.asDiagonal() * flat);
  const Eigen::MatrixXd inverse = ldlt.solve(Eigen::MatrixXd::Identity(12, 12));

  LinearTermsSpec spec{Calibration::kNone, true, {}, regressors};
  const LinearTerms terms(spec, t, w, g);
  ASSERT_EQ(terms.size(), 12);
  EXPECT_EQ(terms.names()[6], "sun_1");
  EXPECT_EQ(terms.names()[11], "eclipse_3");
  EXPECT_EQ(terms.regressor_offset(), 6);
  Eigen::Matrix3Xd e = y;
  const Eigen::VectorXd values = terms.eliminate(e);
  for (int k = 0; k < 12; ++k) EXPECT_NEAR(values[k], c[k], 1e-8 * (1.0 + std::abs(c[k]))) << terms.names()[k];
  const Eigen::VectorXd expected_residual = flat - x * c;
  for (int k = 0; k < 3 * n; ++k) EXPECT_NEAR(e.data()[k], expected_residual[k], 1e-7) << k;
  const Eigen::MatrixXd inv = terms.inverse_normal_matrix();
  for (int a = 0; a < 12; ++a)
    for (int b = 0; b < 12; ++b) EXPECT_NEAR(inv(a, b), inverse(a, b), 1e-9 * std::sqrt(inverse(a, a) * inverse(b, b)));
  // The varying part of the bias: Δ' t + Σ k r, from the values.
  const Eigen::Matrix3Xd varying = varying_bias_nT(spec, t, values);
  for (int k = 0; k < n; ++k)
    for (int i = 0; i < 3; ++i)
      EXPECT_NEAR(varying(i, k),
                  c[3 + i] * t[static_cast<std::size_t>(k)] +
                      c[6 + i] * regressors[0].values[static_cast<std::size_t>(k)] +
                      c[9 + i] * regressors[1].values[static_cast<std::size_t>(k)],
                  1e-6);
}

TEST(BiasRegressors, RefusesSizeMismatchAndNonFiniteValues) {
  const std::vector<double> t{0.0, 1.0, 2.0};
  const Eigen::VectorXd w = Eigen::VectorXd::Ones(3);
  const Eigen::Matrix3Xd g = Eigen::Matrix3Xd::Random(3, 3);
  LinearTermsSpec spec;
  spec.regressors = {BiasRegressor{"sun2", "mA", {1.0, 2.0}}};
  EXPECT_THROW(LinearTerms(spec, t, w, g), NumericalError);
  spec.regressors = {BiasRegressor{"sun2", "mA", {1.0, std::nan(""), 2.0}}};
  EXPECT_THROW(LinearTerms(spec, t, w, g), InputError);
}

struct RegressorExample {
  test::ExampleSession session;
  std::vector<BiasRegressor> regressors;
  FitResult with, without;
};

// 60 min of the example geometry at 5-10 s, 300 nT noise, the bias following both series.
const RegressorExample& regressor_example() {
  static const RegressorExample e = [] {
    test::ExampleSpec spec;
    spec.span_min = 60.0;
    spec.sigma_nT = 300.0;
    RegressorExample out{test::make_example_session(spec), {}, {}, {}};
    out.regressors = regressors_at(out.session.times_s);
    for (Eigen::Index k = 0; k < out.session.h_nT.cols(); ++k) {
      const double t = out.session.times_s[static_cast<std::size_t>(k)];
      out.session.h_nT.col(k) += kSunCoefficient * sun_current_mA(t) + kStep * eclipse_step(t);
    }
    FitOptions options;
    options.bias_regressors = out.regressors;
    out.with = fit(*out.session.model, out.session.h_nT, out.session.truth, options);
    out.without = fit(*out.session.model, out.session.h_nT, out.session.truth, FitOptions{});
    return out;
  }();
  return e;
}

TEST(BiasRegressors, DynamicFitRecoversKnownCoefficientsWithin3Sigma) {
  const RegressorExample& e = regressor_example();
  const FitResult& r = e.with;
  ASSERT_TRUE(r.converged) << r.termination;
  EXPECT_NEAR(r.sigma_nT, 300.0, 300.0 * 0.08);
  const CalibrationResult& c = r.calibration;
  ASSERT_EQ(c.regressors.size(), 2u);
  EXPECT_EQ(c.regressors[0].first, "sun");
  EXPECT_EQ(c.regressors[1].second, "1");
  ASSERT_EQ(c.terms.size(), 9u);  // bias 3, sun 3, eclipse 3
  for (int i = 0; i < 3; ++i) {
    EXPECT_LT(std::abs(c.value[3 + i] - kSunCoefficient[i]), 3.0 * c.sigma[3 + i])
        << "sun_" << i + 1 << " sigma " << c.sigma[3 + i];
    EXPECT_LT(std::abs(c.value[6 + i] - kStep[i]), 3.0 * c.sigma[6 + i])
        << "eclipse_" << i + 1 << " sigma " << c.sigma[6 + i];
    EXPECT_LT(std::abs(r.bias_nT[i] - e.session.bias_nT[i]), 3.0 * r.bias_sigma_nT[i]) << "bias" << i + 1;
  }
  // ĥ + Δ + residual = h: the model output carries the regressors' part.
  for (Eigen::Index k = 0; k < r.residual_nT.cols(); k += 37)
    for (int i = 0; i < 3; ++i)
      EXPECT_NEAR(r.h_model_nT(i, k) + r.bias_nT[i] + r.residual_nT(i, k), e.session.h_nT(i, k), 1e-6);
  // Left out, the same data do not fit: the step alone is 1.2-4.7 µT.
  EXPECT_GT(e.without.sigma_nT, 3.0 * r.sigma_nT);
}

// Φ with eclipse_3 held at the estimate ± 2σ and everything else refitted rises by 4 σ_res² when
// the formal σ is right.
TEST(BiasRegressors, ProfileOfACoefficientMatchesItsFormalSigma) {
  const RegressorExample& e = regressor_example();
  const FitResult& r = e.with;
  const double value = r.calibration.value[8], sigma = r.calibration.sigma[8];
  const double s2 = r.sigma_nT * r.sigma_nT;
  for (double side : {-2.0, 2.0}) {
    FitOptions options;
    options.bias_regressors = e.regressors;
    options.held_linear_terms["eclipse_3"] = value + side * sigma;
    const FitResult held = fit(*e.session.model, e.session.h_nT, InitialGuess{r.initial_state, r.parameters}, options);
    ASSERT_TRUE(held.converged) << held.termination;
    EXPECT_NEAR((held.phi_nT2 - r.phi_nT2) / s2, 4.0, 0.4) << "side " << side;
  }
}

}  // namespace
}  // namespace magrec
