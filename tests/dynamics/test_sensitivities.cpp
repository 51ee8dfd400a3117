// MeasurementModel sensitivities over a 30-minute session in the analytic environment: every one
// of the 16 Jacobian columns of predict() (a torque ramp about axis 2 included: ε and ε̇) against
// central finite differences of predict(), both at tight tolerances (this checks the variational
// equations themselves), and the Jacobian at the default options against the tight one (their
// integration accuracy); without a torque axis the ε, ε̇ columns are zero and the other 14 are bit
// for bit those with the axis and ε = ε̇ = 0; plus the consistency guarantees of the interface (same states with and
// without Jacobian, concurrent const calls, errors).
#include <cmath>
#include <iostream>
#include <memory>
#include <numbers>
#include <thread>

#include <gtest/gtest.h>

#include "analytic_environment.hpp"
#include "common/angles.hpp"
#include "magrec/core/error.hpp"
#include "magrec/dynamics/measurement_model.hpp"
#include "magrec/frames/rotations.hpp"

namespace magrec {
namespace {

using magrec::test::kDeg;

RotationalState initial_state() {
  return {Eigen::Vector3d(2.0, -3.0, 1.5) * kDeg, Eigen::Vector4d(0.3, -0.5, 0.7, 0.2).normalized()};
}

// Applies +delta to parameter `k` of (state, params) in the sense of ModelParameterIndex.
void perturb(int k, double delta, RotationalState& s, ModelParameters& p) {
  if (k <= kTheta3) {
    s.q_body_to_teme =
        quaternion_multiply(s.q_body_to_teme, quaternion_from_rotation_vector(delta * Eigen::Vector3d::Unit(k)));
  } else if (k <= kOmega3) {
    s.omega_body_rad_s[k - kOmega1] += delta;
  } else if (k <= kP3) {
    p.p_seed[k - kP1] += delta;
  } else if (k == kLambda) {
    p.lambda += delta;
  } else if (k == kMu) {
    p.mu += delta;
  } else if (k == kEpsilon) {
    p.epsilon_rad_s2 += delta;
  } else if (k == kEpsilonRate) {
    p.epsilon_rate_rad_s3 += delta;
  } else if (k == kGamma) {
    p.gamma_rad += delta;
  } else if (k == kAlpha) {
    p.alpha_rad += delta;
  } else {
    p.beta_rad += delta;
  }
}

// The seed-like body with a torque about axis 2: ε = 1e-7 rad/s² turns the body by ε t²/2 =
// 0.16 rad about x2 in the 30 minutes (a real CubeSat's order: 4e-9 N m over I2 0.04 kg m²), and
// its ramp ε̇ = 3e-11 rad/s³ (+5.4e-8 rad/s² by the end) by ε̇ t³/6 = 0.03 rad more.
// (At 3e-7 the p1 column's worst entry, 0.6 % of the column maximum, misses the 1e-6 bound by a
// little, 1.3e-6 at steps 1e-8 and 3e-9: the p columns' margin is narrow anyway, 6e-7 at ε = 0.)
ModelParameters torqued_parameters() {
  ModelParameters p = test::seed_like_parameters();
  p.torque_axis = 2;
  p.epsilon_rad_s2 = 1e-7;
  p.epsilon_rate_rad_s3 = 3e-11;
  return p;
}

// Steps balancing truncation (∝ δ²) against the integration noise of the tight runs (∝ 1/δ);
// scanned: the differences are flat to ~1e-8 of the column maximum around these values. ε's
// turns the body by ~ δ t²/2 = 1.6e-5 rad at the end, as the θ steps do, and ε̇'s by δ t³/6 =
// 1e-5 rad.
constexpr double kStep[kNumModelParameters] = {1e-5, 1e-5, 1e-5, 3e-8,  3e-8,  3e-8, 1e-8, 1e-8,
                                               1e-8, 1e-6, 1e-6, 1e-11, 1e-14, 1e-5, 1e-5, 1e-5};

// The central difference of `evaluate(state, params, out)` (a 3 x N output) for parameter k.
template <class Evaluate>
Eigen::VectorXd central_difference(const Evaluate& evaluate, int k, const RotationalState& s0,
                                   const ModelParameters& p0) {
  RotationalState sp = s0, sm = s0;
  ModelParameters pp = p0, pm = p0;
  perturb(k, kStep[k], sp, pp);
  perturb(k, -kStep[k], sm, pm);
  Eigen::Matrix3Xd plus, minus;
  evaluate(sp, pp, plus);
  evaluate(sm, pm, minus);
  return (plus - minus).reshaped() / (2 * kStep[k]);
}

TEST(Sensitivities, AllSixteenColumnsMatchCentralDifferences) {
  auto env = std::make_shared<test::AnalyticEnvironment>();
  const std::vector<double> times = test::uniform_times(1800.0, 10.0);
  const MeasurementModel model(env, times);
  IntegratorOptions tight;
  tight.relative_tolerance = 1e-14;
  tight.absolute_tolerance = 1e-16;
  const MeasurementModel fd_model(env, times, tight);

  const RotationalState s0 = initial_state();
  const ModelParameters p0 = torqued_parameters();
  Eigen::Matrix3Xd h;
  Eigen::MatrixXd jac, jac_default;
  fd_model.predict(s0, p0, h, &jac);
  model.predict(s0, p0, h, &jac_default);
  ASSERT_EQ(jac.rows(), 3 * static_cast<Eigen::Index>(times.size()));
  ASSERT_EQ(jac.cols(), kNumModelParameters);
  ASSERT_EQ(jac_default.rows(), jac.rows());

  const auto field = [&](const RotationalState& s, const ModelParameters& p, Eigen::Matrix3Xd& out) {
    fd_model.predict(s, p, out);
  };
  for (int k = 0; k < kNumModelParameters; ++k) {
    const Eigen::VectorXd fd = central_difference(field, k, s0, p0);
    const double col_max = fd.cwiseAbs().maxCoeff();
    ASSERT_GT(col_max, 0.0) << "column " << k;
    double worst_rel = 0;
    for (Eigen::Index r = 0; r < fd.size(); ++r) {
      // Relative where the derivative is not tiny (>= 1 % of the column's largest entry).
      const double denom = std::max(std::abs(fd[r]), 1e-2 * col_max);
      const double rel = std::abs(jac(r, k) - fd[r]) / denom;
      worst_rel = std::max(worst_rel, rel);
      EXPECT_LE(rel, 1e-6) << "column " << k << " row " << r << " exact " << jac(r, k) << " fd " << fd[r];
    }
    // Default options: the Jacobian's integration error, relative to the column's largest entry.
    const double default_err = (jac_default.col(k) - jac.col(k)).cwiseAbs().maxCoeff() / col_max;
    EXPECT_LE(default_err, 2e-7) << "column " << k;
    std::cout << "[ info ] column " << k << ": max |dh/dq| " << col_max << ", worst rel. error vs FD " << worst_rel
              << ", default-options error / column max " << default_err << "\n";
  }
}

// predict_rates(): ω_D = A ω_B is propagate()'s ω rotated by the device matrix, and its 16
// Jacobian columns match central differences of predict_rates() (same steps, same bound as the
// field's columns above).
TEST(RateSensitivities, AllSixteenColumnsMatchCentralDifferences) {
  auto env = std::make_shared<test::AnalyticEnvironment>();
  const std::vector<double> times = test::uniform_times(1800.0, 10.0);
  IntegratorOptions tight;
  tight.relative_tolerance = 1e-14;
  tight.absolute_tolerance = 1e-16;
  const MeasurementModel fd_model(env, times, tight);
  const RotationalState s0 = initial_state();
  ModelParameters p0 = torqued_parameters();
  p0.gamma_rad = 0.02, p0.alpha_rad = -0.03, p0.beta_rad = 0.05;

  Eigen::Matrix3Xd omega, omega_plain;
  Eigen::MatrixXd jac;
  fd_model.predict_rates(s0, p0, omega, &jac);
  fd_model.predict_rates(s0, p0, omega_plain);
  const std::vector<RotationalState> states = fd_model.propagate(s0, p0);
  const Eigen::Matrix3d a = device_matrix(p0.gamma_rad, p0.alpha_rad, p0.beta_rad);
  for (std::size_t n = 0; n < times.size(); ++n) {
    const Eigen::Vector3d expected = a * states[n].omega_body_rad_s;
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(omega(i, static_cast<Eigen::Index>(n)), expected[i], 1e-15) << n << " " << i;
      EXPECT_EQ(omega_plain(i, static_cast<Eigen::Index>(n)), omega(i, static_cast<Eigen::Index>(n))) << n << " " << i;
    }
  }
  ASSERT_EQ(jac.rows(), 3 * static_cast<Eigen::Index>(times.size()));
  ASSERT_EQ(jac.cols(), kNumModelParameters);
  const auto rates = [&](const RotationalState& s, const ModelParameters& p, Eigen::Matrix3Xd& out) {
    fd_model.predict_rates(s, p, out);
  };
  for (int k = 0; k < kNumModelParameters; ++k) {
    const Eigen::VectorXd fd = central_difference(rates, k, s0, p0);
    const double col_max = fd.cwiseAbs().maxCoeff();
    // (The attitude columns are not zero: it enters the rates through the gravity-gradient and
    // dipole torques.)
    ASSERT_GT(col_max, 0.0) << "column " << k;
    for (Eigen::Index r = 0; r < fd.size(); ++r) {
      const double denom = std::max(std::abs(fd[r]), 1e-2 * col_max);
      EXPECT_LE(std::abs(jac(r, k) - fd[r]) / denom, 1e-6)
          << "column " << k << " row " << r << " exact " << jac(r, k) << " fd " << fd[r];
    }
  }
}

// Without a torque axis the ε column is zero, and every other column (and ĥ) is bit for bit what
// the axis with ε = 0 gives (ε = 0 adds exactly nothing to ω_k', and the columns do not mix).
// Without an axis only 11 sensitivity columns are integrated (measurement_model.cpp): the same numbers.
TEST(Sensitivities, WithoutTorqueAxisTheOtherColumnsAreUnchanged) {
  auto env = std::make_shared<test::AnalyticEnvironment>();
  const MeasurementModel model(env, test::uniform_times(1800.0, 10.0));
  ModelParameters none = test::seed_like_parameters(), axis = none;
  axis.torque_axis = 2;
  Eigen::Matrix3Xd h_none, h_axis;
  Eigen::MatrixXd j_none, j_axis;
  model.predict(initial_state(), none, h_none, &j_none);
  model.predict(initial_state(), axis, h_axis, &j_axis);
  EXPECT_EQ(h_none, h_axis);
  ASSERT_EQ(j_none.cols(), kNumModelParameters);
  for (int k = 0; k < kNumModelParameters; ++k) {
    if (k == kEpsilon || k == kEpsilonRate) continue;
    EXPECT_EQ(j_none.col(k), j_axis.col(k)) << "column " << k;
  }
  EXPECT_TRUE(j_none.col(kEpsilon).isZero(0));
  EXPECT_TRUE(j_none.col(kEpsilonRate).isZero(0));
  EXPECT_GT(j_axis.col(kEpsilon).cwiseAbs().maxCoeff(), 1e9);       // nT per rad/s² over 30 min
  EXPECT_GT(j_axis.col(kEpsilonRate).cwiseAbs().maxCoeff(), 1e11);  // nT per rad/s³ (∝ t³/6)
  // A rate given without an axis is ignored, as ε is.
  ModelParameters rate_only = none;
  rate_only.epsilon_rate_rad_s3 = 1e-9;
  Eigen::Matrix3Xd h_rate_only;
  model.predict(initial_state(), rate_only, h_rate_only);
  EXPECT_EQ(h_rate_only, h_none);
}

TEST(Sensitivities, StatesAndModelDoNotDependOnJacobianRequest) {
  auto env = std::make_shared<test::AnalyticEnvironment>();
  const MeasurementModel model(env, test::uniform_times(3600.0, 7.0));
  const auto states = model.propagate(initial_state(), test::seed_like_parameters());
  Eigen::Matrix3Xd h1, h2;
  Eigen::MatrixXd jac;
  std::vector<RotationalState> s1, s2;
  model.predict(initial_state(), test::seed_like_parameters(), h1, nullptr, &s1);
  model.predict(initial_state(), test::seed_like_parameters(), h2, &jac, &s2);
  ASSERT_EQ(states.size(), s1.size());
  for (std::size_t n = 0; n < states.size(); ++n) {
    EXPECT_EQ(states[n].omega_body_rad_s, s1[n].omega_body_rad_s);
    EXPECT_EQ(states[n].q_body_to_teme, s1[n].q_body_to_teme);
    EXPECT_EQ(states[n].omega_body_rad_s, s2[n].omega_body_rad_s);
    EXPECT_EQ(states[n].q_body_to_teme, s2[n].q_body_to_teme);
  }
  EXPECT_EQ(h1, h2);
}

TEST(Sensitivities, ConcurrentPredictsAgreeWithSerial) {
  auto env = std::make_shared<test::AnalyticEnvironment>();
  const MeasurementModel model(env, test::uniform_times(1800.0, 5.0));
  Eigen::Matrix3Xd h_ref;
  Eigen::MatrixXd j_ref;
  model.predict(initial_state(), test::seed_like_parameters(), h_ref, &j_ref);
  Eigen::Matrix3Xd h[2];
  Eigen::MatrixXd j[2];
  std::thread a([&] { model.predict(initial_state(), test::seed_like_parameters(), h[0], &j[0]); });
  std::thread b([&] { model.predict(initial_state(), test::seed_like_parameters(), h[1], &j[1]); });
  a.join();
  b.join();
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(h[i], h_ref);
    EXPECT_EQ(j[i], j_ref);
  }
}

TEST(MeasurementModel, BadInputsAndDivergenceAreReported) {
  auto env = std::make_shared<test::AnalyticEnvironment>();
  EXPECT_THROW(MeasurementModel(env, {0.0, 10.0, 10.0}), InputError);
  EXPECT_THROW(MeasurementModel(env, {-1.0, 10.0}), InputError);
  EXPECT_THROW(MeasurementModel(nullptr, {0.0}), InputError);
  const MeasurementModel model(env, test::uniform_times(3600.0, 10.0));
  RotationalState zero_q = initial_state();
  zero_q.q_body_to_teme.setZero();
  EXPECT_THROW(model.propagate(zero_q, test::seed_like_parameters()), InputError);
  ModelParameters singular = test::seed_like_parameters();
  singular.lambda = 2.0;
  singular.mu = -0.5;  // 1 + λμ = 0: I2 = 0, the equations blow up
  EXPECT_THROW(model.propagate(initial_state(), singular), NumericalError);
  IntegratorOptions few;
  few.max_steps = 20;
  const MeasurementModel limited(env, test::uniform_times(3600.0, 10.0), few);
  EXPECT_THROW(limited.propagate(initial_state(), test::seed_like_parameters()), NumericalError);
  // Initial quaternion not exactly unit: normalised on entry.
  RotationalState scaled = initial_state();
  scaled.q_body_to_teme *= 3.0;
  const auto a = model.propagate(scaled, test::seed_like_parameters());
  const auto b = model.propagate(initial_state(), test::seed_like_parameters());
  EXPECT_LT((a.back().q_body_to_teme - b.back().q_body_to_teme).norm(), 1e-12);
}

}  // namespace
}  // namespace magrec
