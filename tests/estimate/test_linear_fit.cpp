// The fit and its formal errors on a linear toy model, against the analytic least-squares
// solution with the bias as three explicit unknowns (normal equations solved by LDLT, a path
// independent of the fit's QR/SVD), and a Monte-Carlo check that the formal σ matches the scatter.
// Units: nT (device frame D), parameters in the units of parameters.hpp.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>

#include "magrec/core/error.hpp"
#include "magrec/estimate/bias_projection.hpp"
#include "magrec/estimate/fit.hpp"
#include "toy_models.hpp"

namespace magrec {
namespace {

struct Truth {
  RotationalState state;
  ModelParameters params;
};

Truth linear_truth() {
  Truth t;
  t.state.omega_body_rad_s = Eigen::Vector3d(0.01, -0.02, 0.005);
  t.params.p_seed = Eigen::Vector3d(1e-4, -2e-4, 5e-5);
  t.params.lambda = 1.2;
  t.params.mu = 0.3;
  t.params.gamma_rad = 0.02;
  t.params.alpha_rad = -0.05;
  t.params.beta_rad = 0.1;
  return t;
}

InitialGuess perturbed(const Truth& t) {
  InitialGuess g{t.state, t.params};
  g.state.omega_body_rad_s *= 1.3;
  g.parameters.p_seed *= 0.5;
  g.parameters.lambda = 1.0;
  g.parameters.mu = 0.1;
  g.parameters.gamma_rad = 0.0;
  g.parameters.alpha_rad = 0.0;
  g.parameters.beta_rad = 0.0;
  return g;
}

// The explicit-bias least-squares solution: unknowns (free parameters, Δ1, Δ2, Δ3).
struct ExplicitSolution {
  Eigen::VectorXd x;    // free parameters then the 3 biases
  Eigen::MatrixXd cov;  // σ² (XᵀX)⁻¹
  double phi = 0.0;
  double sigma2 = 0.0;
};

ExplicitSolution explicit_bias_solution(const test::LinearToyModel& model, const Eigen::Matrix3Xd& h,
                                        const std::vector<int>& free,
                                        const Eigen::Matrix<double, kNumFitParameters, 1>& fixed_x) {
  const Eigen::Index n = h.cols();
  const Eigen::Index m = static_cast<Eigen::Index>(free.size());
  Eigen::MatrixXd g;
  Eigen::Matrix3Xd c;
  {
    RotationalState s;
    ModelParameters p;
    unpack_parameters(fixed_x, s, p);
    model.predict(s, p, c, &g);  // c = model at the fixed values; then remove the free part
  }
  Eigen::MatrixXd x_design(3 * n, m + 3);
  x_design.setZero();
  Eigen::VectorXd y(3 * n);
  for (Eigen::Index r = 0; r < 3 * n; ++r) {
    double free_part = 0.0;
    for (Eigen::Index a = 0; a < m; ++a) {
      x_design(r, a) = g(r, free[static_cast<std::size_t>(a)]);
      free_part += g(r, free[static_cast<std::size_t>(a)]) * fixed_x[free[static_cast<std::size_t>(a)]];
    }
    x_design(r, m + r % 3) = 1.0;
    y[r] = h(r % 3, r / 3) - (c(r % 3, r / 3) - free_part);
  }
  const Eigen::MatrixXd normal = x_design.transpose() * x_design;
  Eigen::LDLT<Eigen::MatrixXd> ldlt(normal);
  ExplicitSolution s;
  s.x = ldlt.solve(x_design.transpose() * y);
  s.phi = (y - x_design * s.x).squaredNorm();
  s.sigma2 = s.phi / static_cast<double>(3 * n - m - 3);
  s.cov = s.sigma2 * ldlt.solve(Eigen::MatrixXd::Identity(m + 3, m + 3));
  return s;
}

TEST(LinearFit, BiasEliminationEqualsExplicitBiasLeastSquares) {
  const test::LinearToyModel model(150, 7);
  const Truth truth = linear_truth();
  const Eigen::Vector3d bias(1e5, -7e4, 3e4);  // raw-sensor hard-iron offsets
  const Eigen::Matrix3Xd h = test::simulate(model, truth.state, truth.params, bias, 50.0, 11);
  FitOptions options;
  options.fixed.by_name["attitude"] = std::nullopt;
  const FitResult r = fit(model, h, perturbed(truth), options);
  ASSERT_TRUE(r.converged) << r.termination;

  std::vector<int> free;
  for (int j = 3; j < kNumFitParameters; ++j)
    if (j != kEpsilon && j != kEpsilonRate) free.push_back(j);  // ε, ε̇ are held without a torque axis
  const ExplicitSolution e = explicit_bias_solution(model, h, free, pack_parameters(truth.state, truth.params));
  ASSERT_EQ(r.num_free, 11);
  EXPECT_EQ(r.parameter_order.front(), "omega1");
  EXPECT_EQ(r.degrees_of_freedom, 3.0 * 150 - 11 - 3);
  EXPECT_NEAR(r.phi_nT2, e.phi, 1e-9 * e.phi);
  EXPECT_NEAR(r.sigma_nT * r.sigma_nT, e.sigma2, 1e-9 * e.sigma2);
  for (int a = 0; a < 11; ++a) {
    const int j = free[static_cast<std::size_t>(a)];
    const double sd = std::sqrt(e.cov(a, a));
    EXPECT_NEAR(r.value[static_cast<std::size_t>(j)], e.x[a], 1e-4 * sd)
        << fit_parameter_names()[static_cast<std::size_t>(j)];
    EXPECT_NEAR(r.sigma[static_cast<std::size_t>(j)], sd, 1e-7 * sd);
    for (int b = 0; b < 11; ++b) {
      EXPECT_NEAR(r.covariance(a, b), e.cov(a, b), 1e-7 * std::sqrt(e.cov(a, a) * e.cov(b, b)));
      EXPECT_NEAR(r.correlation(a, b), e.cov(a, b) / std::sqrt(e.cov(a, a) * e.cov(b, b)), 1e-7);
    }
  }
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(r.bias_nT[i], e.x[11 + i], 1e-4 * std::sqrt(e.cov(11 + i, 11 + i)));
    EXPECT_NEAR(r.bias_sigma_nT[i], std::sqrt(e.cov(11 + i, 11 + i)), 1e-7 * std::sqrt(e.cov(11 + i, 11 + i)));
  }
  // The seed's literal form Φ = Σ_i {Σ_n r² − N Δ_i²} at the solution.
  Eigen::Matrix3Xd raw = h - r.h_model_nT;
  const Eigen::Vector3d mean = raw.rowwise().mean();
  const double seed_phi = raw.squaredNorm() - 150.0 * mean.squaredNorm();
  // The literal form cancels Σ r² ~ N |Δ|² (here ~1e13 nT²) down to Φ ~ 1e6 nT²: its own rounding is
  // ~1e-16 Σ r² per operation, so allow a few hundred of those as well as 1e-9 Φ.
  EXPECT_NEAR(r.phi_nT2, seed_phi, std::max(1e-9 * seed_phi, 1e-13 * raw.squaredNorm()));
}

TEST(LinearFit, FixedParametersReduceTheDegreesOfFreedom) {
  const test::LinearToyModel model(120, 3);
  const Truth truth = linear_truth();
  const Eigen::Matrix3Xd h = test::simulate(model, truth.state, truth.params, Eigen::Vector3d(2e4, 0, -1e4), 30.0, 5);
  FitOptions options = {};
  options.fixed = FixedParameters::parse("attitude, lambda=1.25, p2, device");
  InitialGuess start = perturbed(truth);
  start.parameters.p_seed[1] = -1.5e-4;  // p2 fixed at this initial value
  const FitResult r = fit(model, h, start, options);
  ASSERT_TRUE(r.converged);
  EXPECT_EQ(r.num_free, 6);  // ω1..3, p1, p3, μ
  EXPECT_EQ(r.degrees_of_freedom, 3.0 * 120 - 6 - 3);
  EXPECT_EQ(r.parameter_order, (std::vector<std::string>{"omega1", "omega2", "omega3", "p1", "p3", "mu"}));
  EXPECT_EQ(r.value[kLambda], 1.25);
  EXPECT_EQ(r.value[kP2], -1.5e-4);
  EXPECT_EQ(r.value[kGamma], 0.0);
  EXPECT_FALSE(r.free[kLambda]);
  EXPECT_TRUE(std::isnan(r.sigma[kLambda]));

  Eigen::Matrix<double, kNumFitParameters, 1> at = pack_parameters(start.state, start.parameters);
  at[kLambda] = 1.25;
  const std::vector<int> free = {kOmega1, kOmega2, kOmega3, kP1, kP3, kMu};
  const ExplicitSolution e = explicit_bias_solution(model, h, free, at);
  for (int a = 0; a < 6; ++a) {
    const auto j = static_cast<std::size_t>(free[static_cast<std::size_t>(a)]);
    EXPECT_NEAR(r.value[j], e.x[a], 1e-4 * std::sqrt(e.cov(a, a)));
    EXPECT_NEAR(r.sigma[j], std::sqrt(e.cov(a, a)), 1e-7 * std::sqrt(e.cov(a, a)));
  }
  EXPECT_NEAR(r.phi_nT2, e.phi, 1e-9 * e.phi);
}

TEST(LinearFit, ZeroIterationsEvaluatesAtTheInitialValues) {
  const test::LinearToyModel model(80, 9);
  const Truth truth = linear_truth();
  const Eigen::Matrix3Xd h = test::simulate(model, truth.state, truth.params, Eigen::Vector3d(1e5, 1e5, 1e5), 40.0, 2);
  FitOptions options;
  options.max_iterations = 0;
  options.fixed.by_name["attitude"] = std::nullopt;
  const InitialGuess start = perturbed(truth);
  const FitResult r = fit(model, h, start, options);
  EXPECT_EQ(r.iterations, 0);
  EXPECT_EQ(r.value[kLambda], start.parameters.lambda);
  EXPECT_EQ(r.value[kOmega2], start.state.omega_body_rad_s[1]);
  // Φ there, by hand: residuals minus their per-component mean.
  Eigen::Matrix3Xd m;
  model.predict(start.state, start.parameters, m, nullptr);
  Eigen::Matrix3Xd e = h - m;
  e.colwise() -= e.rowwise().mean();
  EXPECT_NEAR(r.phi_nT2, e.squaredNorm(), 1e-10 * e.squaredNorm());
  EXPECT_NEAR(functional_phi(model, h, start), e.squaredNorm(), 1e-10 * e.squaredNorm());
  EXPECT_NEAR(r.sigma_nT, std::sqrt(e.squaredNorm() / (3.0 * 80 - 11 - 3)), 1e-9 * r.sigma_nT);
}

TEST(LinearFit, DegenerateAndCorrelatedColumnsAreReported) {
  test::LinearToyModel model(100, 21);
  // p2 column = 2 x p1 column: only p1 + 2 p2 is determined.
  model.g().col(kP2) = 2.0 * model.g().col(kP1);
  // gamma nearly collinear with alpha: correlation close to -1 (or 1).
  std::mt19937_64 rng(99);
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::VectorXd noise(model.g().rows());
  for (Eigen::Index r = 0; r < noise.size(); ++r) noise[r] = 0.05 * 1000.0 * normal(rng);
  model.g().col(kGamma) = model.g().col(kAlpha) + noise;
  const Truth truth = linear_truth();
  const Eigen::Matrix3Xd h = test::simulate(model, truth.state, truth.params, Eigen::Vector3d::Zero(), 20.0, 4);
  FitOptions options;
  options.fixed.by_name["attitude"] = std::nullopt;
  const FitResult r = fit(model, h, perturbed(truth), options);
  bool p1_flag = false, p2_flag = false, corr_flag = false;
  for (const auto& w : r.warnings) {
    // One sentence for the cause (correlation_diagnosis.hpp), naming what is not determined.
    const bool undetermined = w.find("not determined") != std::string::npos;
    if (undetermined && w.find("p1") != std::string::npos) p1_flag = true;
    if (undetermined && w.find("p2") != std::string::npos) p2_flag = true;
    if (w.find("correlation") != std::string::npos && w.find("gamma") != std::string::npos &&
        w.find("alpha") != std::string::npos)
      corr_flag = true;
  }
  EXPECT_TRUE(p1_flag);
  EXPECT_TRUE(p2_flag);
  EXPECT_TRUE(corr_flag);

  EXPECT_TRUE(std::isnan(r.sigma[kP1]));
  EXPECT_TRUE(std::isfinite(r.sigma[kLambda]));
  EXPECT_GT(r.condition_number, 1e12);
}

TEST(LinearFit, FormalSigmaMatchesMonteCarloScatter) {
  const test::LinearToyModel model(60, 13);
  const Truth truth = linear_truth();
  FitOptions options;
  options.fixed.by_name["attitude"] = std::nullopt;
  const int runs = 300;
  std::vector<std::size_t> free;  // ω, p, λ, μ, γ, α, β (ε is held without a torque axis)
  for (int j = 3; j < kNumFitParameters; ++j)
    if (j != kEpsilon && j != kEpsilonRate) free.push_back(static_cast<std::size_t>(j));
  const auto m = static_cast<Eigen::Index>(free.size());
  Eigen::MatrixXd estimates(runs, m);
  Eigen::VectorXd mean_sigma = Eigen::VectorXd::Zero(m);
  for (int k = 0; k < runs; ++k) {
    const Eigen::Matrix3Xd h =
        test::simulate(model, truth.state, truth.params, Eigen::Vector3d(5e4, -5e4, 1e3), 100.0, 1000 + k);
    const FitResult r = fit(model, h, InitialGuess{truth.state, truth.params}, options);
    for (Eigen::Index a = 0; a < m; ++a) {
      estimates(k, a) = r.value[free[static_cast<std::size_t>(a)]];
      mean_sigma[a] += r.sigma[free[static_cast<std::size_t>(a)]] / runs;
    }
  }
  for (Eigen::Index a = 0; a < m; ++a) {
    const double mean = estimates.col(a).mean();
    const double sd = std::sqrt((estimates.col(a).array() - mean).square().sum() / (runs - 1));
    // 300 runs: the sample sd has a relative standard error of ~4 %.
    EXPECT_GT(sd / mean_sigma[a], 0.85) << fit_parameter_names()[free[static_cast<std::size_t>(a)]];
    EXPECT_LT(sd / mean_sigma[a], 1.15) << fit_parameter_names()[free[static_cast<std::size_t>(a)]];
  }
}

TEST(LinearFit, BadInputsAreInputErrors) {
  const test::LinearToyModel model(5, 1);
  const Truth truth = linear_truth();
  Eigen::Matrix3Xd h = test::simulate(model, truth.state, truth.params, Eigen::Vector3d::Zero(), 1.0, 1);
  EXPECT_THROW(fit(model, h, perturbed(truth)), InputError);  // 15 residuals < 14 + 3
  FitOptions options;
  options.fixed = FixedParameters::parse("attitude,omega,p,device");
  EXPECT_NO_THROW(fit(model, h, perturbed(truth), options));  // 15 > 2 + 3
  h(1, 2) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(fit(model, h, perturbed(truth), options), InputError);
  EXPECT_THROW(FixedParameters::parse("lambda=abc"), InputError);
  EXPECT_THROW(FixedParameters::parse("nu=1"), InputError);
  EXPECT_THROW(FixedParameters::parse("attitude=1"), InputError);
  const Eigen::Matrix3Xd wrong(3, 4);
  EXPECT_THROW(fit(model, wrong, perturbed(truth), options), InputError);
}

TEST(BiasProjection, WeightedMeanRemoval) {
  Eigen::Matrix3Xd r(3, 4);
  r << 1, 2, 3, 4, 10, 10, 10, 10, -1, 1, -1, 1;
  Eigen::VectorXd w(4);
  w << 1, 1, 2, 0;
  Eigen::Matrix3Xd copy = r;
  const Eigen::Vector3d mean = project_out_bias(copy, &w);
  EXPECT_DOUBLE_EQ(mean[0], (1 + 2 + 6) / 4.0);
  EXPECT_DOUBLE_EQ(mean[1], 10.0);
  EXPECT_DOUBLE_EQ(mean[2], (-1 + 1 - 2) / 4.0);
  EXPECT_DOUBLE_EQ(copy(0, 3), 4.0 - 9.0 / 4.0);
  // Projected Jacobian rows: a constant column (same value in every row of one component) vanishes.
  Eigen::MatrixXd j = Eigen::MatrixXd::Zero(12, 2);
  for (int k = 0; k < 4; ++k) {
    j(3 * k + 1, 0) = 5.0;
    j(3 * k, 1) = k;
  }
  const Eigen::MatrixXd means = project_out_bias_jacobian(j, nullptr);
  EXPECT_DOUBLE_EQ(means(1, 0), 5.0);
  EXPECT_DOUBLE_EQ(means(0, 1), 1.5);
  EXPECT_DOUBLE_EQ(j.col(0).norm(), 0.0);
  EXPECT_DOUBLE_EQ(j(9, 1), 1.5);
}

TEST(Parameters, InertiaDomain) {
  EXPECT_TRUE(inertia_ratios_physical(1.226, 0.306));
  EXPECT_FALSE(inertia_ratios_physical(2.5, 0.1));   // I1 = 2.5 > I2 + I3 = 2.25
  EXPECT_FALSE(inertia_ratios_physical(1.0, 1.2));   // I2 = 2.2 > I1 + I3 = 2
  EXPECT_FALSE(inertia_ratios_physical(1.0, -1.1));  // I3 = 1 > I1 + I2 = 0.9
  EXPECT_FALSE(inertia_ratios_physical(-1.0, 0.0));
  double l = 3.0, m = 0.2;
  clamp_inertia_ratios(l, m);
  EXPECT_TRUE(inertia_ratios_physical(l, m));
  const Eigen::Vector3d moments = principal_moments(1.226, 0.306);
  EXPECT_DOUBLE_EQ(moments[1], 1.0 + 1.226 * 0.306);
}

}  // namespace
}  // namespace magrec
