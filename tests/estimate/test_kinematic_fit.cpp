// The nonlinear path of the fit on the constant-rate kinematic model: its analytic Jacobian and
// the attitude manifold against central finite differences, the Ceres cost function against
// Ceres' numeric GradientChecker, recovery of a known truth from a perturbed start with 1e5-nT
// hard-iron offsets, the robust loss on data with outliers, and σ against Monte-Carlo scatter.
// Units: nT (D), rad, rad/s, s since t1.
#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>

#include "estimate/attitude_manifold.hpp"
#include "estimate/projected_residual_cost.hpp"
#include "magrec/estimate/fit.hpp"
#include "magrec/estimate/kinematic_model.hpp"
#include "magrec/frames/rotations.hpp"
#include "toy_models.hpp"

namespace magrec {
namespace {

std::vector<double> uniform_times(int n, double step_s) {
  std::vector<double> t(static_cast<std::size_t>(n));
  for (int k = 0; k < n; ++k) t[static_cast<std::size_t>(k)] = step_s * k;
  return t;
}

KinematicModel toy_kinematic_model(int n, double step_s) {
  const auto times = uniform_times(n, step_s);
  return KinematicModel(UtcInstant::parse("2013-05-16T20:25:29Z"), times, test::toy_field_samples(times));
}

RotationalState truth_state() {
  RotationalState s;
  s.omega_body_rad_s = Eigen::Vector3d(0.02, -0.035, 0.05);
  s.q_body_to_teme = Eigen::Vector4d(0.5, -0.3, 0.7, 0.2).normalized();
  return s;
}

ModelParameters truth_params() {
  ModelParameters p;
  p.gamma_rad = 0.024;
  p.alpha_rad = 0.16;
  p.beta_rad = -0.191;
  return p;
}

// The body-frame rotation vector taking `truth` to `estimate`: estimate = truth ∘ exp(δθ).
Eigen::Vector3d rotation_error(const Eigen::Vector4d& truth, const Eigen::Vector4d& estimate) {
  Eigen::Vector4d dq = quaternion_multiply(quaternion_conjugate(truth), estimate);
  if (dq[0] < 0) dq = -dq;
  return 2.0 * std::asin(std::min(1.0, dq.tail<3>().norm())) * dq.tail<3>().normalized();
}

TEST(KinematicModel, JacobianMatchesCentralDifferences) {
  const KinematicModel model = toy_kinematic_model(60, 7.0);
  const RotationalState s = truth_state();
  const ModelParameters p = truth_params();
  Eigen::Matrix3Xd h;
  Eigen::MatrixXd j;
  model.predict(s, p, h, &j);
  ASSERT_EQ(j.rows(), 180);
  ASSERT_EQ(j.cols(), kNumModelParameters);
  for (int c = 0; c < kNumModelParameters; ++c) {
    const double step = c < 3 ? 1e-6 : (c < 6 ? 1e-8 : 1e-6);
    auto shifted = [&](double sign) {
      RotationalState s2 = s;
      ModelParameters p2 = p;
      if (c < 3) {
        Eigen::Vector3d d = Eigen::Vector3d::Zero();
        d[c] = sign * step;
        s2.q_body_to_teme = quaternion_multiply(s.q_body_to_teme, quaternion_from_rotation_vector(d));
      } else {
        auto x = pack_parameters(s2, p2);
        x[c] += sign * step;
        unpack_parameters(x, s2, p2);
      }
      Eigen::Matrix3Xd out;
      model.predict(s2, p2, out, nullptr);
      return out;
    };
    const Eigen::Matrix3Xd plus = shifted(1.0), minus = shifted(-1.0);
    const Eigen::Matrix3Xd fd = (plus - minus) / (2.0 * step);
    const double scale = std::max(1.0, j.col(c).cwiseAbs().maxCoeff());
    for (Eigen::Index r = 0; r < j.rows(); ++r) {
      EXPECT_NEAR(j(r, c), fd(r % 3, r / 3), 1e-5 * scale) << "column " << c << " row " << r;
    }
  }
}

TEST(AttitudeManifold, PlusMinusAndJacobians) {
  const detail::BodyRotationManifold manifold;
  const Eigen::Vector4d q = Eigen::Vector4d(0.3, 0.5, -0.1, 0.8).normalized();
  const Eigen::Vector3d d(0.01, -0.2, 0.05);
  Eigen::Vector4d qp;
  ASSERT_TRUE(manifold.Plus(q.data(), d.data(), qp.data()));
  // Plus is the right (body-frame) increment Q ∘ exp(δ).
  const Eigen::Vector4d expected = quaternion_multiply(q, quaternion_from_rotation_vector(d));
  for (int i = 0; i < 4; ++i) EXPECT_NEAR(qp[i], expected[i], 1e-15);
  EXPECT_NEAR(qp.norm(), 1.0, 1e-15);
  Eigen::Vector3d back;
  ASSERT_TRUE(manifold.Minus(qp.data(), q.data(), back.data()));
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(back[i], d[i], 1e-14);
  // PlusJacobian by central differences.
  Eigen::Matrix<double, 4, 3, Eigen::RowMajor> m;
  ASSERT_TRUE(manifold.PlusJacobian(q.data(), m.data()));
  for (int c = 0; c < 3; ++c) {
    Eigen::Vector3d e = Eigen::Vector3d::Zero();
    e[c] = 1e-7;
    Eigen::Vector4d a, b;
    manifold.Plus(q.data(), e.data(), a.data());
    const Eigen::Vector3d me = -e;
    manifold.Plus(q.data(), me.data(), b.data());
    for (int i = 0; i < 4; ++i) EXPECT_NEAR(m(i, c), (a[i] - b[i]) / 2e-7, 1e-8);
  }
  // The ambient Jacobian built from a tangent one reproduces it through PlusJacobian.
  Eigen::MatrixXd jt(5, 3);
  jt << 1, 2, 3, -4, 5, 6, 7, 8, -9, 0.5, 0, 1, 2, 2, 2;
  Eigen::Matrix<double, 5, 4, Eigen::RowMajor> ambient;
  detail::ambient_from_tangent(jt, q, ambient.data());
  const Eigen::MatrixXd round = ambient * m;
  for (int r = 0; r < 5; ++r) {
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(round(r, c), jt(r, c), 1e-13);
  }
}

// The cost function's residuals and Jacobian (bias projected, weighted, attitude through the
// manifold) against central differences of its own residuals.
TEST(ProjectedResidualCost, JacobianMatchesCentralDifferences) {
  const KinematicModel model = toy_kinematic_model(40, 9.0);
  const RotationalState s = truth_state();
  const ModelParameters p = truth_params();
  const Eigen::Matrix3Xd h = test::simulate(model, s, p, Eigen::Vector3d(1e5, -1e5, 5e4), 100.0, 3);
  const Eigen::VectorXd weights = Eigen::VectorXd::LinSpaced(40, 0.5, 1.0);  // exercise the weighted projection
  detail::EvaluationCache cache;
  const detail::ProjectedResidualCost cost(model, h, weights, cache);
  // Near (not at) the truth, so that the residuals are not just noise.
  Eigen::Vector4d q =
      quaternion_multiply(s.q_body_to_teme, quaternion_from_rotation_vector(Eigen::Vector3d(0.05, 0, -0.03)));
  auto x = pack_parameters(s, p);
  x[kOmega2] += 0.002;
  x[kAlpha] += 0.01;
  std::vector<double> scalars(x.data() + 3, x.data() + kNumFitParameters);
  auto evaluate = [&](const Eigen::Vector4d& qq, const std::vector<double>& sc, std::vector<std::vector<double>>* jac) {
    std::vector<const double*> blocks = {qq.data()};
    for (const double& v : sc) blocks.push_back(&v);
    std::vector<double> r(120);
    std::vector<double*> jp;
    if (jac) {
      jac->assign(kNumFitParameters - 2, {});
      (*jac)[0].resize(480);
      for (int b = 1; b < kNumFitParameters - 2; ++b) (*jac)[static_cast<std::size_t>(b)].resize(120);
      for (auto& v : *jac) jp.push_back(v.data());
    }
    EXPECT_TRUE(cost.Evaluate(blocks.data(), r.data(), jac ? jp.data() : nullptr));
    return Eigen::VectorXd(Eigen::Map<Eigen::VectorXd>(r.data(), 120));
  };
  std::vector<std::vector<double>> jac;
  const Eigen::VectorXd r0 = evaluate(q, scalars, &jac);
  // The residuals: weighted, bias-projected, by hand.
  {
    RotationalState st = s;
    st.q_body_to_teme = q;
    ModelParameters pp;
    unpack_parameters(x, st, pp);
    Eigen::Matrix3Xd hm;
    model.predict(st, pp, hm, nullptr);
    const Eigen::Matrix3Xd e = h - hm;
    const Eigen::Vector3d mean = e * weights / weights.sum();
    for (int k = 0; k < 40; ++k) {
      for (int i = 0; i < 3; ++i) EXPECT_NEAR(r0[3 * k + i], std::sqrt(weights[k]) * (e(i, k) - mean[i]), 1e-8);
    }
  }
  detail::BodyRotationManifold manifold;
  Eigen::Matrix<double, 4, 3, Eigen::RowMajor> plus_jac;
  manifold.PlusJacobian(q.data(), plus_jac.data());
  const Eigen::MatrixXd ambient = Eigen::Map<Eigen::Matrix<double, 120, 4, Eigen::RowMajor>>(jac[0].data());
  const Eigen::MatrixXd tangent = ambient * plus_jac;
  for (int c = 0; c < kNumFitParameters; ++c) {
    Eigen::VectorXd plus, minus;
    double step;
    if (c < 3) {
      step = 1e-6;
      Eigen::Vector3d d = Eigen::Vector3d::Zero();
      d[c] = step;
      Eigen::Vector4d qp, qm;
      manifold.Plus(q.data(), d.data(), qp.data());
      const Eigen::Vector3d md = -d;
      manifold.Plus(q.data(), md.data(), qm.data());
      plus = evaluate(qp, scalars, nullptr);
      minus = evaluate(qm, scalars, nullptr);
    } else {
      step = c < 6 ? 1e-8 : 1e-6;
      auto sp = scalars, sm = scalars;
      sp[static_cast<std::size_t>(c - 3)] += step;
      sm[static_cast<std::size_t>(c - 3)] -= step;
      plus = evaluate(q, sp, nullptr);
      minus = evaluate(q, sm, nullptr);
    }
    const Eigen::VectorXd fd = (plus - minus) / (2.0 * step);
    for (int r = 0; r < 120; ++r) {
      const double user = c < 3 ? tangent(r, c) : jac[static_cast<std::size_t>(c - 2)][static_cast<std::size_t>(r)];
      const double scale = std::max(1.0, fd.cwiseAbs().maxCoeff());
      EXPECT_NEAR(user, fd[r], 2e-6 * scale) << "column " << c << " row " << r;
    }
  }
}

TEST(KinematicFit, RecoversTruthWithLargeHardIronBias) {
  const KinematicModel model = toy_kinematic_model(400, 3.0);
  const RotationalState s = truth_state();
  const ModelParameters p = truth_params();
  const Eigen::Vector3d bias(1e5, -1.2e5, 8e4);
  const Eigen::Matrix3Xd h = test::simulate(model, s, p, bias, 300.0, 42);
  FitOptions options;
  options.fixed = FixedParameters::parse("p,inertia,device");
  InitialGuess start{s, p};
  start.state.q_body_to_teme =
      quaternion_multiply(s.q_body_to_teme, quaternion_from_rotation_vector(Eigen::Vector3d(0.15, -0.1, 0.08)));
  start.state.omega_body_rad_s *= 1.002;
  const FitResult r = fit(model, h, start, options);
  ASSERT_TRUE(r.converged) << r.termination;
  EXPECT_TRUE(r.warnings.empty());
  const FitResult at_truth = fit(model, h, InitialGuess{s, p}, options);
  EXPECT_NEAR(r.phi_nT2, at_truth.phi_nT2, 1e-3 * at_truth.phi_nT2);
  EXPECT_NEAR(r.sigma_nT, 300.0, 300.0 * 0.06);
  const auto truth = pack_parameters(s, p);
  for (int j : r.free_indices) {
    if (j < 3) continue;
    const auto k = static_cast<std::size_t>(j);
    EXPECT_LT(std::abs(r.value[k] - truth[j]), 4.0 * r.sigma[k]) << fit_parameter_names()[k];
  }
  // Attitude: the rotation from truth to estimate, in units of its σ.
  const Eigen::Vector4d dq =
      quaternion_multiply(quaternion_conjugate(s.q_body_to_teme), r.initial_state.q_body_to_teme);
  const Eigen::Vector3d dtheta = 2.0 * dq.tail<3>() * (dq[0] < 0 ? -1.0 : 1.0);
  for (int i = 0; i < 3; ++i) EXPECT_LT(std::abs(dtheta[i]), 4.0 * r.sigma[static_cast<std::size_t>(i)]);
  for (int i = 0; i < 3; ++i) EXPECT_LT(std::abs(r.bias_nT[i] - bias[i]), 4.0 * r.bias_sigma_nT[i]);
  EXPECT_NEAR(r.initial_state.q_body_to_teme.norm(), 1.0, 1e-15);
}

// Without dynamics nothing ties the body frame to the device frame: a rotation of A is undone by
// rotating ω and the attitude, a 3-dimensional null space the covariance must flag.
TEST(KinematicFit, DeviceAnglesAreDegenerateWithoutDynamics) {
  const KinematicModel model = toy_kinematic_model(200, 3.0);
  const Eigen::Matrix3Xd h = test::simulate(model, truth_state(), truth_params(), Eigen::Vector3d(1e5, 0, 0), 100.0, 4);
  FitOptions options;
  options.fixed = FixedParameters::parse("p,inertia");
  const FitResult r = fit(model, h, InitialGuess{truth_state(), truth_params()}, options);
  EXPECT_EQ(r.num_free, 9);
  EXPECT_EQ(r.singular_values.size(), 9);
  EXPECT_LT(r.singular_values[6], 1e-9 * r.singular_values[0]);
  EXPECT_GT(r.singular_values[5], 1e-4 * r.singular_values[0]);
  EXPECT_TRUE(std::isnan(r.sigma[kGamma]));
  EXPECT_FALSE(r.warnings.empty());
}

TEST(KinematicFit, RobustLossRejectsOutliers) {
  const KinematicModel model = toy_kinematic_model(300, 4.0);
  const RotationalState s = truth_state();
  const ModelParameters p = truth_params();
  Eigen::Matrix3Xd h = test::simulate(model, s, p, Eigen::Vector3d(3e4, 0, -2e4), 100.0, 8);
  for (int k = 5; k < 300; k += 20) h.col(k) += Eigen::Vector3d(15000.0, -9000.0, 12000.0);  // 5 % telemetry hits
  FitOptions options;
  options.fixed = FixedParameters::parse("p,inertia,device");
  const FitResult plain = fit(model, h, InitialGuess{s, p}, options);
  options.robust_loss = RobustLoss::kCauchy;
  options.robust_scale_nT = 300.0;
  const FitResult robust = fit(model, h, InitialGuess{s, p}, options);
  ASSERT_TRUE(robust.converged) << robust.termination;
  const auto truth = pack_parameters(s, p);
  double worst_plain = 0.0, worst_robust = 0.0;
  for (int j : robust.free_indices) {
    if (j < 3) continue;
    const auto k = static_cast<std::size_t>(j);
    worst_robust = std::max(worst_robust, std::abs(robust.value[k] - truth[j]) / robust.sigma[k]);
    worst_plain = std::max(worst_plain, std::abs(plain.value[k] - truth[j]) / robust.sigma[k]);
  }
  EXPECT_LT(worst_robust, 4.0);
  EXPECT_GT(worst_plain, worst_robust);
  EXPECT_LT(robust.weights.minCoeff(), 0.01);  // the outliers are down-weighted
  EXPECT_NEAR(robust.sigma_nT, 100.0, 15.0);
}

TEST(KinematicFit, FormalSigmaMatchesMonteCarloScatter) {
  const KinematicModel model = toy_kinematic_model(120, 5.0);
  const RotationalState s = truth_state();
  const ModelParameters p = truth_params();
  FitOptions options;
  options.fixed = FixedParameters::parse("p,inertia,device");
  const int runs = 120;
  const std::vector<int> cols = {kOmega1, kOmega2, kOmega3, kTheta1, kTheta2, kTheta3};
  Eigen::MatrixXd est(runs, 6);
  Eigen::VectorXd mean_sigma = Eigen::VectorXd::Zero(6);
  for (int k = 0; k < runs; ++k) {
    const Eigen::Matrix3Xd h = test::simulate(model, s, p, Eigen::Vector3d(1e5, 1e5, -1e5), 500.0, 500 + k);
    const FitResult r = fit(model, h, InitialGuess{s, p}, options);
    for (int a = 0; a < 6; ++a) {
      const auto c = static_cast<std::size_t>(cols[static_cast<std::size_t>(a)]);
      est(k, a) = c < 3 ? rotation_error(s.q_body_to_teme, r.initial_state.q_body_to_teme)[static_cast<Eigen::Index>(c)]
                        : r.value[c];
      mean_sigma[a] += r.sigma[c] / runs;
    }
  }
  for (int a = 0; a < 6; ++a) {
    const double mean = est.col(a).mean();
    const double sd = std::sqrt((est.col(a).array() - mean).square().sum() / (runs - 1));
    EXPECT_GT(sd / mean_sigma[a], 0.78) << a;  // 120 runs: ~6.5 % standard error of the sd
    EXPECT_LT(sd / mean_sigma[a], 1.22) << a;
  }
}

}  // namespace
}  // namespace magrec
