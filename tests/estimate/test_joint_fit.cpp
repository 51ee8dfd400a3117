// The joint fit of several sessions (joint_fit.hpp) against independent references: with one
// session it is fit() (the same problem, solved by another linear solver and assembled another
// way); its Jacobian, shared columns included, against central finite differences of its own
// residuals at tight integration tolerances; its solution is a stationary point of the joint Φ
// (Jᵀr = 0); results are bit-identical for any number of threads; and bad input is refused.
// Sessions: the example geometry (example_session.hpp) cut short. Units: nT (D), rad, rad/s, seed
// units for p, s since t1.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "example_session.hpp"
#include "magrec/core/error.hpp"
#include "magrec/estimate/joint_fit.hpp"
#include "magrec/frames/rotations.hpp"

namespace magrec {
// Helpers under a name of their own (a unity build compiles several test files together).
namespace joint_fit_test {

// A short example session (30 min at 5-10 s: about 240 samples) with its own attitude, rate and
// noise by `variant`.
test::ExampleSession joint_test_session(int variant, double span_min = 30.0) {
  test::ExampleSpec spec;
  spec.span_min = span_min;
  spec.sigma_nT = 100.0;
  spec.noise_seed = 1000 + static_cast<std::uint64_t>(variant);
  if (variant % 2 == 1) {
    spec.omega_rad_s = Eigen::Vector3d(-0.03, 0.025, 0.045);
    spec.quaternion = Eigen::Vector4d(0.1, 0.6, -0.3, 0.7);
  }
  if (variant >= 2) spec.p_seed = Eigen::Vector3d(-2e-5, 4e-5, 1e-5);
  return test::make_example_session(spec);
}

// The truth moved off the minimum: every degree of freedom a little, the device angles to 0.
InitialGuess joint_start_off_truth(const InitialGuess& truth) {
  InitialGuess g = truth;
  g.state.q_body_to_teme = quaternion_multiply(truth.state.q_body_to_teme,
                                               quaternion_from_rotation_vector(Eigen::Vector3d(0.01, -0.02, 0.015)));
  g.state.omega_body_rad_s *= 1.0003;
  g.parameters.lambda += 0.01;
  g.parameters.mu -= 0.01;
  g.parameters.gamma_rad = g.parameters.alpha_rad = g.parameters.beta_rad = 0.0;
  g.parameters.p_seed *= 0.8;
  return g;
}

JointSession joint_session(const test::ExampleSession& s, const InitialGuess& start, const std::string& id = "") {
  return JointSession{id, std::make_shared<MeasurementForwardModel>(*s.model), s.h_nT, start, {}, {}};
}

// |a − b| relative to max(|a|, |b|, floor).
double joint_relative_difference(double a, double b, double floor = 1e-300) {
  return std::abs(a - b) / std::max({std::abs(a), std::abs(b), floor});
}

// Returns the largest relative difference of the parameter values. With `sigma_tolerance` > 0 the
// values are compared in units of their σ instead (the sparse path's stop in the flat directions).
double expect_same_joint_fit(const FitResult& single, const FitResult& joint, double tolerance,
                             double sigma_tolerance = 0.0) {
  EXPECT_EQ(single.free_indices, joint.free_indices);
  if (single.free_indices != joint.free_indices) return 1.0;
  double worst = 0.0;
  for (int j = kOmega1; j < kNumFitParameters; ++j) {
    const auto u = static_cast<std::size_t>(j);
    EXPECT_EQ(single.free[u], joint.free[u]) << fit_parameter_names()[u];
    if (!single.free[u]) continue;  // ε without a torque axis
    worst = std::max(worst, joint_relative_difference(single.value[u], joint.value[u]));
    if (sigma_tolerance > 0.0)
      EXPECT_LT(std::abs(single.value[u] - joint.value[u]), sigma_tolerance * single.sigma[u])
          << fit_parameter_names()[u];
    else EXPECT_LT(joint_relative_difference(single.value[u], joint.value[u]), tolerance) << fit_parameter_names()[u];
    EXPECT_LT(joint_relative_difference(single.sigma[u], joint.sigma[u]), 1e3 * tolerance) << fit_parameter_names()[u];
  }
  for (int i = 0; i < 4; ++i)
    EXPECT_NEAR(single.initial_state.q_body_to_teme[i], joint.initial_state.q_body_to_teme[i], tolerance);
  EXPECT_LT(joint_relative_difference(single.phi_nT2, joint.phi_nT2), tolerance);
  EXPECT_LT(joint_relative_difference(single.sigma_nT, joint.sigma_nT), tolerance);
  EXPECT_EQ(single.degrees_of_freedom, joint.degrees_of_freedom);
  for (int i = 0; i < 3; ++i) EXPECT_LT(joint_relative_difference(single.bias_nT[i], joint.bias_nT[i]), tolerance);
  const auto m = static_cast<Eigen::Index>(single.free_indices.size());
  for (Eigen::Index a = 0; a < m; ++a)
    for (Eigen::Index b = 0; b < m; ++b)
      EXPECT_LT(std::abs(single.correlation(a, b) - joint.correlation(a, b)), 1e3 * tolerance);
  return worst;
}

// With one session the joint problem is fit()'s: the same minimum, σ's and covariance. The dense
// QR solver takes the path of fit() without its coarse phase (the joint fit has none); the sparse
// one another path to the same minimum, so both are run with tight tolerances. The sparse path
// then stops within ~3e-6 σ of fit()'s minimum (3.6e-7 relative in the poorly determined p2;
// 13 iterations against fit()'s 27), so its values are compared in σ.
TEST(JointFit, OneSessionIsTheSingleSessionFit) {
  const test::ExampleSession s = joint_test_session(0);
  const InitialGuess start = joint_start_off_truth(s.truth);
  FitOptions no_coarse;
  no_coarse.coarse_tolerance_factor = 1.0;
  const FitResult single = fit(*s.model, s.h_nT, start, no_coarse);
  ASSERT_TRUE(single.converged) << single.termination;
  JointFitOptions options;
  options.linear_solver = JointLinearSolver::kDenseQr;
  const JointFitResult dense = joint_fit({joint_session(s, start)}, options);
  ASSERT_TRUE(dense.converged) << dense.termination;
  ASSERT_EQ(dense.sessions.size(), 1u);
  const double dense_worst = expect_same_joint_fit(single, dense.sessions.front(), 1e-8);
  EXPECT_LT(joint_relative_difference(single.sigma_nT, dense.sigma_nT), 1e-8);
  EXPECT_EQ(dense.num_free, single.num_free);

  FitOptions tight;
  tight.function_tolerance = 1e-15;
  tight.parameter_tolerance = 1e-15;
  tight.max_iterations = 500;
  const FitResult single_tight = fit(*s.model, s.h_nT, start, tight);
  options.linear_solver = JointLinearSolver::kSparseNormalCholesky;
  options.fit = tight;
  const JointFitResult sparse = joint_fit({joint_session(s, start)}, options);
  ASSERT_TRUE(sparse.converged) << sparse.termination;
  const double sparse_worst = expect_same_joint_fit(single_tight, sparse.sessions.front(), 1e-8, 1e-4);
  // The shared block of the joint covariance is the single fit's λ..β block.
  for (std::size_t a = 0; a < sparse.shared_indices.size(); ++a) {
    EXPECT_LT(joint_relative_difference(sparse.shared_sigma[static_cast<Eigen::Index>(a)],
                                        single_tight.sigma[static_cast<std::size_t>(sparse.shared_indices[a])]),
              1e-6);
  }
  std::cout << "one session: " << dense.iterations << " iterations (dense), " << sparse.iterations
            << " (sparse, tight); largest relative difference of a value from fit()'s " << dense_worst << " (dense), "
            << sparse_worst << " (sparse); lambda " << sparse.shared_value[0] << " +- " << sparse.shared_sigma[0]
            << "\n";
}

// The same with each session's linear terms beyond the bias (a symmetric S and a drift): the joint
// fit eliminates them per session as fit() does, with their covariance.
TEST(JointFit, OneSessionWithCalibrationIsTheSingleSessionFit) {
  const test::ExampleSession s = joint_test_session(1);
  const InitialGuess start = joint_start_off_truth(s.truth);
  FitOptions calibrated;
  calibrated.calibration = Calibration::kSymmetric;
  calibrated.bias_drift = true;
  calibrated.coarse_tolerance_factor = 1.0;  // fit()'s path, as the dense joint fit's
  const FitResult single = fit(*s.model, s.h_nT, start, calibrated);
  ASSERT_TRUE(single.converged) << single.termination;
  JointFitOptions options;
  options.linear_solver = JointLinearSolver::kDenseQr;
  options.fit = calibrated;
  const JointFitResult joint = joint_fit({joint_session(s, start)}, options);
  ASSERT_TRUE(joint.converged) << joint.termination;
  const FitResult& r = joint.sessions.front();
  expect_same_joint_fit(single, r, 1e-8);
  ASSERT_EQ(single.calibration.terms, r.calibration.terms);
  for (Eigen::Index k = 0; k < single.calibration.value.size(); ++k) {
    EXPECT_LT(joint_relative_difference(single.calibration.value[k], r.calibration.value[k], 1e-12), 1e-8)
        << single.calibration.terms[static_cast<std::size_t>(k)];
    EXPECT_LT(joint_relative_difference(single.calibration.sigma[k], r.calibration.sigma[k]), 1e-6)
        << single.calibration.terms[static_cast<std::size_t>(k)];
  }
  EXPECT_EQ(joint.degrees_of_freedom, single.degrees_of_freedom);
}

// A soft-iron / scale matrix (symmetric) that the simulated readings are multiplied by.
Eigen::Matrix3d joint_test_calibration() {
  Eigen::Matrix3d s;
  s << 1.02, 0.01, -0.005, 0.01, 0.985, 0.008, -0.005, 0.008, 1.01;
  return s;
}

// A shared calibration is solved for as parameters (S ĝ in the model), not eliminated. With one
// session the problem is still fit()'s with that calibration eliminated by projection: the two
// formulations must reach the same minimum, the same σ's, the same S and bias with the same σ's
// (Kaufman's covariance of the eliminated terms there, the Gauss–Newton covariance of S here).
TEST(JointFit, OneSessionWithASharedCalibrationIsTheSingleSessionFit) {
  const test::ExampleSession s = joint_test_session(1);
  const Eigen::Matrix3Xd h = joint_test_calibration() * s.h_nT;
  const InitialGuess start = joint_start_off_truth(s.truth);
  FitOptions tight;
  tight.calibration = Calibration::kSymmetric;
  tight.function_tolerance = 1e-15;
  tight.parameter_tolerance = 1e-15;
  tight.max_iterations = 500;
  tight.coarse_tolerance_factor = 1.0;  // fit()'s path, as the dense joint fit's
  const FitResult single = fit(*s.model, h, start, tight);
  ASSERT_TRUE(single.converged) << single.termination;
  JointFitOptions options;
  options.fit = tight;
  options.shared = {"inertia", "calibration"};
  const JointFitResult joint =
      joint_fit({JointSession{"", std::make_shared<MeasurementForwardModel>(*s.model), h, start, {}, {}}}, options);
  ASSERT_TRUE(joint.converged) << joint.termination;
  const FitResult& r = joint.sessions.front();
  expect_same_joint_fit(single, r, 1e-7);
  ASSERT_EQ(joint.calibration_names, (std::vector<std::string>{"S11", "S12", "S13", "S22", "S23", "S33"}));
  EXPECT_EQ(joint.parameter_order[2], "S11");
  EXPECT_EQ(joint.shared_calibration, Calibration::kSymmetric);
  const Eigen::Matrix3d s_true = joint_test_calibration();
  for (Eigen::Index e = 0; e < 6; ++e) {
    const std::string& name = joint.calibration_names[static_cast<std::size_t>(e)];
    ASSERT_EQ(single.calibration.terms[static_cast<std::size_t>(e)], name);
    EXPECT_LT(joint_relative_difference(single.calibration.value[e], joint.calibration_value[e], 1e-3), 1e-7) << name;
    EXPECT_LT(joint_relative_difference(single.calibration.sigma[e], joint.calibration_sigma[e]), 1e-5) << name;
    // Recovered: within 3σ of the matrix the readings were multiplied by.
    const int i = name[1] - '1', j = name[2] - '1';
    EXPECT_LT(std::abs(joint.calibration_value[e] - s_true(i, j)), 3.0 * joint.calibration_sigma[e]) << name;
    EXPECT_EQ(r.calibration.matrix(i, j), joint.calibration_value[e]) << name;
    EXPECT_EQ(r.calibration.matrix(j, i), joint.calibration_value[e]) << name;
    EXPECT_EQ(r.calibration.matrix_sigma(i, j), joint.calibration_sigma[e]) << name;
  }
  for (int i = 0; i < 3; ++i)
    EXPECT_LT(joint_relative_difference(single.bias_sigma_nT[i], r.bias_sigma_nT[i]), 1e-5) << "bias " << i;
  EXPECT_EQ(joint.degrees_of_freedom, single.degrees_of_freedom);
  std::cout << "shared S, one session: S11 " << joint.calibration_value[0] << " +- " << joint.calibration_sigma[0]
            << " (fit(): " << single.calibration.value[0] << " +- " << single.calibration.sigma[0] << ")\n";
}

// Four sessions of one satellite whose magnetometer multiplies the field by the same S: the joint
// fit with λ, μ, γ, α, β and S shared recovers all of them within 3σ, and S is better determined
// than by any one session alone (its own fit with the calibration eliminated).
TEST(JointFit, SharedCalibrationOfFourSessionsRecoversTheTruth) {
  const Eigen::Matrix3d s_true = joint_test_calibration();
  std::vector<test::ExampleSession> examples;
  std::vector<JointSession> sessions;
  FitOptions calibrated;
  calibrated.calibration = Calibration::kSymmetric;
  double best_single_sigma_s12 = 1e300;
  for (int v = 0; v < 4; ++v) {
    examples.push_back(joint_test_session(v));
    const test::ExampleSession& e = examples.back();
    const Eigen::Matrix3Xd h = s_true * e.h_nT;
    const InitialGuess start = joint_start_off_truth(e.truth);
    const FitResult alone = fit(*e.model, h, start, calibrated);
    best_single_sigma_s12 = std::min(best_single_sigma_s12, alone.calibration.sigma[1]);
    sessions.push_back(JointSession{"", std::make_shared<MeasurementForwardModel>(*e.model), h, start, {}, {}});
  }
  JointFitOptions options;
  options.fit = calibrated;
  options.shared = {"lambda", "mu", "gamma", "alpha", "beta", "calibration"};
  const JointFitResult joint = joint_fit(sessions, options);
  ASSERT_TRUE(joint.converged) << joint.termination;
  const InitialGuess& truth = examples.front().truth;
  const double truth_values[] = {truth.parameters.lambda, truth.parameters.mu, truth.parameters.gamma_rad,
                                 truth.parameters.alpha_rad, truth.parameters.beta_rad};
  for (Eigen::Index a = 0; a < 5; ++a)
    EXPECT_LT(std::abs(joint.shared_value[a] - truth_values[a]), 3.0 * joint.shared_sigma[a])
        << joint.shared_names[static_cast<std::size_t>(a)];
  for (Eigen::Index e = 0; e < 6; ++e) {
    const std::string& name = joint.calibration_names[static_cast<std::size_t>(e)];
    const int i = name[1] - '1', j = name[2] - '1';
    EXPECT_LT(std::abs(joint.calibration_value[e] - s_true(i, j)), 3.0 * joint.calibration_sigma[e]) << name;
  }
  EXPECT_LT(joint.calibration_sigma[1], best_single_sigma_s12);
  std::cout << "shared S, four sessions: S12 " << joint.calibration_value[1] << " +- " << joint.calibration_sigma[1]
            << " (truth " << s_true(0, 1) << "; best single session +- " << best_single_sigma_s12 << ")\n";
}

// Central differences of the stacked residuals against the assembled Jacobian, at a point off the
// minimum of two sessions with λ, μ, γ, α, β shared and p each session's own (every column kind:
// θ, ω, p own, the five shared), and with a shared symmetric S away from I (its six columns, and
// S in every other column). Tight integration tolerances make the differences accurate.
void check_joint_jacobian(bool share_calibration) {
  IntegratorOptions tight;
  tight.relative_tolerance = 1e-14;
  tight.absolute_tolerance = 1e-16;
  std::vector<test::ExampleSession> examples;
  std::vector<JointSession> sessions;
  for (int v = 0; v < 2; ++v) {
    examples.push_back(joint_test_session(v + 1, 15.0));
    const test::ExampleSession& e = examples.back();
    auto model =
        std::make_shared<MeasurementForwardModel>(std::make_unique<MeasurementModel>(e.environment, e.times_s, tight));
    sessions.push_back(JointSession{"", model, e.h_nT, joint_start_off_truth(e.truth), {}, {}});
  }
  JointFitOptions options;
  options.shared_initial = {{"lambda", 1.25}, {"mu", 0.3}, {"gamma", 0.02}, {"alpha", 0.15}, {"beta", -0.18}};
  const std::size_t num_s = share_calibration ? 6 : 0;
  if (share_calibration) {
    options.fit.calibration = Calibration::kSymmetric;
    options.shared.push_back("calibration");
    const Eigen::Matrix3d s = joint_test_calibration();
    options.shared_initial.insert(
        {{"S11", s(0, 0)}, {"S12", s(0, 1)}, {"S13", s(0, 2)}, {"S22", s(1, 1)}, {"S23", s(1, 2)}, {"S33", s(2, 2)}});
  }
  const JointEvaluation at = evaluate_joint_problem(sessions, options);
  ASSERT_EQ(at.parameter_order.size(), 5u + num_s + 2u * 9u);
  EXPECT_EQ(at.parameter_order[0], "lambda");
  if (share_calibration) {
    EXPECT_EQ(at.parameter_order[5], "S11");
  }
  EXPECT_EQ(at.parameter_order[5 + num_s], "s1.theta1");
  EXPECT_EQ(at.parameter_order[14 + num_s], "s2.theta1");
  const Eigen::Index rows_1 = 3 * sessions[0].h_measured_nT.cols();

  // Steps as tests/dynamics/test_sensitivities.cpp (truncation against integration noise).
  const auto step_of = [](int j) {
    if (j <= kTheta3) return 1e-5;
    if (j <= kOmega3) return 3e-8;
    if (j <= kP3) return 1e-8;
    if (j == kLambda || j == kMu) return 1e-6;
    return 1e-5;
  };
  for (std::size_t c = 0; c < at.parameter_order.size(); ++c) {
    const std::string& name = at.parameter_order[c];
    const auto dot = name.find('.');
    const int k = dot == std::string::npos ? -1 : name[1] - '1';
    const bool entry = name.size() == 3 && name[0] == 'S';
    const int j = entry ? -1 : fit_parameter_index(dot == std::string::npos ? name : name.substr(dot + 1));
    ASSERT_TRUE(entry || j >= 0) << name;
    const double h = entry ? 1e-6 : step_of(j);
    Eigen::VectorXd r[2];
    for (int side = 0; side < 2; ++side) {
      const double delta = side == 0 ? h : -h;
      std::vector<JointSession> moved = sessions;
      JointFitOptions moved_options = options;
      if (k < 0) {
        moved_options.shared_initial[name] += delta;
      } else {
        InitialGuess& g = moved[static_cast<std::size_t>(k)].initial;
        Eigen::Matrix<double, kNumFitParameters, 1> x = pack_parameters(g.state, g.parameters);
        if (j <= kTheta3) {
          g.state.q_body_to_teme = quaternion_multiply(
              g.state.q_body_to_teme, quaternion_from_rotation_vector(delta * Eigen::Vector3d::Unit(j)));
        } else {
          x[j] += delta;
          const Eigen::Vector4d q = g.state.q_body_to_teme;
          unpack_parameters(x, g.state, g.parameters);
          g.state.q_body_to_teme = q;
        }
      }
      r[side] = evaluate_joint_problem(moved, moved_options).residual_nT;
    }
    const Eigen::VectorXd fd = (r[0] - r[1]) / (2.0 * h);
    const Eigen::VectorXd analytic = at.jacobian.col(static_cast<Eigen::Index>(c));
    const double scale = analytic.cwiseAbs().maxCoeff();
    ASSERT_GT(scale, 0.0) << name;
    // Flat to ~1e-8 of the column maximum at these steps (test_sensitivities.cpp); 1e-6 leaves room
    // for the bias projection and the shared columns' two sessions.
    EXPECT_LT((fd - analytic).cwiseAbs().maxCoeff(), 1e-6 * scale) << name;
    // Block structure: a session's own columns are zero in the other session's rows; shared
    // columns are not.
    const double in_first = analytic.head(rows_1).cwiseAbs().maxCoeff();
    const double in_second = analytic.tail(analytic.size() - rows_1).cwiseAbs().maxCoeff();
    if (k == 0) {
      EXPECT_EQ(in_second, 0.0) << name;
    } else if (k == 1) {
      EXPECT_EQ(in_first, 0.0) << name;
    } else {
      EXPECT_TRUE(in_first > 0.0 && in_second > 0.0) << name;
    }
  }
}

TEST(JointFit, JacobianMatchesFiniteDifferences) { check_joint_jacobian(false); }
TEST(JointFit, JacobianWithASharedCalibrationMatchesFiniteDifferences) { check_joint_jacobian(true); }

// Three sessions, λ, μ, γ, α, β shared: the solution is a stationary point of the joint Φ (the
// gradient Jᵀr of the assembled Jacobian vanishes there, which the solver never sees in this
// form), and the numbers are the same bits on 1 and 3 threads.
TEST(JointFit, StationaryAndBitIdenticalWhateverTheNumberOfThreads) {
  std::vector<test::ExampleSession> examples;
  std::vector<JointSession> sessions;
  for (int v = 0; v < 3; ++v) examples.push_back(joint_test_session(v));
  for (int v = 0; v < 3; ++v)
    sessions.push_back(joint_session(examples[static_cast<std::size_t>(v)],
                                     joint_start_off_truth(examples[static_cast<std::size_t>(v)].truth)));
  JointFitOptions options;
  options.threads = 1;
  const JointFitResult one = joint_fit(sessions, options);
  options.threads = 3;
  const JointFitResult three = joint_fit(sessions, options);
  ASSERT_TRUE(one.converged) << one.termination;
  EXPECT_EQ(one.iterations, three.iterations);
  EXPECT_EQ(one.phi_nT2, three.phi_nT2);
  for (Eigen::Index a = 0; a < one.shared_value.size(); ++a) {
    EXPECT_EQ(one.shared_value[a], three.shared_value[a]);
    EXPECT_EQ(one.shared_sigma[a], three.shared_sigma[a]);
  }
  EXPECT_TRUE(one.covariance == three.covariance);
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_TRUE(one.sessions[k].initial_state.q_body_to_teme == three.sessions[k].initial_state.q_body_to_teme);
    EXPECT_TRUE(one.sessions[k].value == three.sessions[k].value);
  }

  // Stationarity: restart the evaluation at the solution.
  std::vector<JointSession> at = sessions;
  JointFitOptions at_options;
  for (std::size_t k = 0; k < 3; ++k)
    at[k].initial = InitialGuess{one.sessions[k].initial_state, one.sessions[k].parameters};
  for (std::size_t a = 0; a < one.shared_names.size(); ++a)
    at_options.shared_initial[one.shared_names[a]] = one.shared_value[static_cast<Eigen::Index>(a)];
  const JointEvaluation e = evaluate_joint_problem(at, at_options);
  EXPECT_NEAR(e.residual_nT.squaredNorm(), one.phi_nT2, 1e-12 * one.phi_nT2);
  // Cosine of the angle between the residual and each column; at a minimum of a fit to noise it
  // is zero up to the convergence tolerance (relative decrease of Φ below 1e-10). Away from the
  // minimum (the perturbed start) it is of order 0.1-1.
  const double r_norm = e.residual_nT.norm();
  double worst = 0.0;
  for (Eigen::Index c = 0; c < e.jacobian.cols(); ++c)
    worst = std::max(worst, std::abs(e.jacobian.col(c).dot(e.residual_nT)) / (e.jacobian.col(c).norm() * r_norm));
  EXPECT_LT(worst, 1e-5);
  std::cout << "three sessions: " << one.iterations << " iterations, worst cosine at the solution " << worst
            << ", lambda " << one.shared_value[0] << " +- " << one.shared_sigma[0] << "\n";
}

// λ shared and μ each session's own (the solver then stays in (λ, μ)), γ held for all at a given
// value: the held value is kept exactly and has no σ, the free ones recover the truth.
TEST(JointFit, MixedSharingAndAHeldSharedParameter) {
  std::vector<test::ExampleSession> examples;
  std::vector<JointSession> sessions;
  for (int v = 0; v < 2; ++v) examples.push_back(joint_test_session(v));
  for (int v = 0; v < 2; ++v) {
    const test::ExampleSession& e = examples[static_cast<std::size_t>(v)];
    sessions.push_back(joint_session(e, joint_start_off_truth(e.truth)));
  }
  JointFitOptions options;
  options.shared = {"lambda", "gamma", "alpha", "beta"};
  options.fit.fixed = FixedParameters::parse("gamma=0.024");
  const JointFitResult r = joint_fit(sessions, options);
  ASSERT_TRUE(r.converged) << r.termination;
  ASSERT_EQ(r.shared_names, (std::vector<std::string>{"lambda", "gamma", "alpha", "beta"}));
  EXPECT_FALSE(r.shared_free[1]);
  EXPECT_EQ(r.shared_value[1], 0.024);
  EXPECT_TRUE(std::isnan(r.shared_sigma[1]));
  EXPECT_EQ(r.parameter_order.size(), 3u + 2u * 10u);  // λ, α, β; per session θ, ω, p, μ
  const ModelParameters& truth = examples.front().truth.parameters;
  EXPECT_LT(std::abs(r.shared_value[0] - truth.lambda), 3.0 * r.shared_sigma[0]);
  for (const FitResult& s : r.sessions) {
    EXPECT_EQ(s.parameters.gamma_rad, 0.024);
    EXPECT_FALSE(s.free[kGamma]);
    EXPECT_TRUE(s.free[kMu]);
    EXPECT_LT(std::abs(s.value[kMu] - truth.mu), 3.0 * s.sigma[kMu]);
  }
}

TEST(JointFit, RefusesBadInput) {
  const test::ExampleSession s = joint_test_session(0);
  const JointSession a = joint_session(s, s.truth, "a");
  EXPECT_THROW(joint_fit({}), InputError);
  EXPECT_THROW(joint_fit({a, a}), InputError);  // duplicate id
  JointFitOptions options;
  options.shared = {"lambda", "omega1"};
  EXPECT_THROW(joint_fit({a}, options), InputError);
  options.shared = {"calibration"};
  EXPECT_THROW(joint_fit({a}, options), InputError);  // no calibration mode to share
  options.fit.calibration = Calibration::kScale;
  options.fit.held_linear_terms = {{"S11", 1.0}};
  EXPECT_THROW(joint_fit({a}, options), InputError);  // an entry of the shared S held
  options.fit.held_linear_terms.clear();
  options.fit.bias_regressors = {BiasRegressor{"r", "1", std::vector<double>(240, 0.0)}};
  EXPECT_THROW(joint_fit({a}, options), InputError);  // regressors are each session's
  options.fit.bias_regressors.clear();
  JointSession regressed = a;
  regressed.bias_regressors = {BiasRegressor{"r", "1", std::vector<double>(3, 0.0)}};
  EXPECT_THROW(joint_fit({regressed}, options), InputError);  // not one value per time
  options.fit.calibration = Calibration::kNone;
  options.shared = {"inertia"};
  options.fit.robust_loss = RobustLoss::kHuber;
  EXPECT_THROW(joint_fit({a}, options), InputError);
  JointFitOptions held_term;
  held_term.fit.held_linear_terms = {{"S12", 0.0}};  // no calibration: S12 is not a term
  EXPECT_THROW(joint_fit({a}, held_term), InputError);
  JointSession held = a;
  held.fixed = FixedParameters::parse("lambda");
  EXPECT_THROW(joint_fit({held}, JointFitOptions{}), InputError);  // a shared name held per session
  JointSession short_h = a;
  short_h.h_measured_nT = s.h_nT.leftCols(10);
  EXPECT_THROW(joint_fit({short_h}, JointFitOptions{}), InputError);
  EXPECT_EQ(parse_shared_parameters("device, inertia").indices,
            (std::vector<int>{kLambda, kMu, kGamma, kAlpha, kBeta}));
  EXPECT_FALSE(parse_shared_parameters("device, inertia").calibration);
  EXPECT_TRUE(parse_shared_parameters("lambda,calibration").calibration);
  EXPECT_THROW(parse_shared_parameters("lambda,nu"), InputError);
}

}  // namespace joint_fit_test
}  // namespace magrec
