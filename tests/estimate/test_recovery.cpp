// Recovery of a known truth with the real MeasurementModel and SessionEnvironment (SGP4 + IGRF) on
// the example geometry (example_session.hpp: synthetic Aist-like TLE, 214 min at 5-10 s,
// σ = 817 nT, hard-iron bias ~1e5 nT): the local fit from a perturbed start and the global search
// from no prior both reach Φ within 0.1 % of the fit started at the truth, with every parameter
// within 4 formal σ of the truth; the global search is bit-identical on 1 and 2 threads; the axis
// relabelling of body_frame_convention.hpp leaves the model's measurements unchanged.
// Units: nT (D), rad, rad/s, seed units for p, s since t1.
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <numbers>

#include "example_session.hpp"
#include "magrec/estimate/body_frame_convention.hpp"
#include "magrec/estimate/global_search.hpp"
#include "magrec/estimate/kinematic_model.hpp"
#include "magrec/frames/rotations.hpp"

namespace magrec {
namespace {

const test::ExampleSession& example() {
  static const test::ExampleSession session = test::make_example_session();
  return session;
}

const FitResult& fit_from_truth() {
  static const FitResult r = fit(*example().model, example().h_nT, example().truth);
  return r;
}

// Largest |estimate − truth| / σ over the 14 degrees of freedom (attitude as a rotation vector).
double worst_z(const FitResult& r, const InitialGuess& truth) {
  const auto x = pack_parameters(truth.state, truth.parameters);
  double worst = 0.0;
  for (int j = kOmega1; j < kNumFitParameters; ++j) {
    const auto k = static_cast<std::size_t>(j);
    if (!r.free[k]) continue;
    worst = std::max(worst, std::abs(r.value[k] - x[j]) / r.sigma[k]);
  }
  Eigen::Vector4d dq =
      quaternion_multiply(quaternion_conjugate(truth.state.q_body_to_teme), r.initial_state.q_body_to_teme);
  if (dq[0] < 0.0) dq = -dq;
  for (int i = 0; i < 3; ++i) worst = std::max(worst, std::abs(2.0 * dq[1 + i]) / r.sigma[static_cast<std::size_t>(i)]);
  return worst;
}

TEST(Recovery, FitStartedAtTheTruthIsConsistent) {
  const FitResult& r = fit_from_truth();
  ASSERT_TRUE(r.converged) << r.termination;
  EXPECT_EQ(r.N, static_cast<int>(example().times_s.size()));
  EXPECT_NEAR(r.sigma_nT, example().sigma_nT, 0.05 * example().sigma_nT);
  EXPECT_LT(worst_z(r, example().truth), 4.0);
  for (int i = 0; i < 3; ++i) EXPECT_LT(std::abs(r.bias_nT[i] - example().bias_nT[i]), 4.0 * r.bias_sigma_nT[i]);
  std::cout << "example: sigma " << r.sigma_nT << " nT, lambda " << r.value[kLambda] << " +- " << r.sigma[kLambda]
            << ", mu " << r.value[kMu] << " +- " << r.sigma[kMu] << ", gamma +- " << r.sigma[kGamma] << ", alpha +- "
            << r.sigma[kAlpha] << ", beta +- " << r.sigma[kBeta] << ", worst |z| " << worst_z(r, example().truth)
            << "\n";
}

TEST(Recovery, LocalFitFromAPerturbedStart) {
  const test::ExampleSession& s = example();
  InitialGuess start = s.truth;
  start.state.q_body_to_teme = quaternion_multiply(
      s.truth.state.q_body_to_teme, quaternion_from_rotation_vector(Eigen::Vector3d(0.01, -0.02, 0.015)));
  start.state.omega_body_rad_s *= 1.0002;
  start.parameters.lambda += 0.005;
  start.parameters.mu -= 0.005;
  start.parameters.gamma_rad = start.parameters.alpha_rad = start.parameters.beta_rad = 0.0;
  start.parameters.p_seed.setZero();
  const FitResult r = fit(*s.model, s.h_nT, start);
  ASSERT_TRUE(r.converged) << r.termination;
  EXPECT_LT(std::abs(r.phi_nT2 / fit_from_truth().phi_nT2 - 1.0), 1e-3);
  EXPECT_LT(worst_z(r, s.truth), 4.0);
  std::cout << "perturbed start: " << r.iterations << " iterations, Phi ratio " << r.phi_nT2 / fit_from_truth().phi_nT2
            << ", worst |z| " << worst_z(r, s.truth) << "\n";
}

TEST(Recovery, GlobalSearchFromNoPrior) {
  const test::ExampleSession& s = example();
  GlobalSearchOptions options;
  options.threads = 2;
  int progress_calls = 0;
  double last_fraction = -1.0;
  bool monotone = true;
  options.progress = [&](const std::string&, double f) {
    ++progress_calls;
    monotone = monotone && f >= last_fraction;
    last_fraction = f;
  };
  const GlobalSearchResult g =
      global_search(*s.environment, s.times_s, s.h_nT, measurement_model_factory(s.environment), options);
  const FitResult r = fit(*s.model, s.h_nT, g.guess);
  ASSERT_TRUE(r.converged) << r.termination;
  EXPECT_LT(std::abs(r.phi_nT2 / fit_from_truth().phi_nT2 - 1.0), 1e-3);
  EXPECT_LT(worst_z(r, s.truth), 4.0);
  EXPECT_GT(progress_calls, 3);
  EXPECT_TRUE(monotone);
  EXPECT_EQ(last_fraction, 1.0);
  std::cout << "global search: Phi ratio " << r.phi_nT2 / fit_from_truth().phi_nT2 << ", worst |z| "
            << worst_z(r, s.truth) << "\n";
  for (const auto& line : g.log) std::cout << "  " << line << "\n";
}

TEST(GlobalSearch, BitIdenticalWhateverTheNumberOfThreads) {
  test::ExampleSpec spec;
  spec.span_min = 25.0;
  spec.sigma_nT = 200.0;
  const test::ExampleSession s = test::make_example_session(spec);
  GlobalSearchOptions options;
  options.threads = 1;
  const GlobalSearchResult one =
      global_search(*s.environment, s.times_s, s.h_nT, measurement_model_factory(s.environment), options);
  options.threads = 2;
  const GlobalSearchResult two =
      global_search(*s.environment, s.times_s, s.h_nT, measurement_model_factory(s.environment), options);
  options.threads = 5;
  const GlobalSearchResult five =
      global_search(*s.environment, s.times_s, s.h_nT, measurement_model_factory(s.environment), options);
  for (const GlobalSearchResult* other : {&two, &five}) {
    EXPECT_EQ(one.phi_nT2, other->phi_nT2);
    EXPECT_EQ(one.guess.state.q_body_to_teme, other->guess.state.q_body_to_teme);
    EXPECT_EQ(one.guess.state.omega_body_rad_s, other->guess.state.omega_body_rad_s);
    EXPECT_EQ(one.guess.parameters.lambda, other->guess.parameters.lambda);
    EXPECT_EQ(one.guess.parameters.p_seed, other->guess.parameters.p_seed);
    EXPECT_EQ(one.guess.parameters.beta_rad, other->guess.parameters.beta_rad);
    EXPECT_EQ(one.log, other->log);
  }
}

// The same motion seen through a relabelling of the body axes (v' = qᵀ v), built by hand, not
// by body_frame_convention.cpp: moments permuted, p' = qᵀ p I1 / I1', A' = A q, C(Q') = C(Q) q,
// ω' = qᵀ ω. The torque, if any, is left to the caller.
void relabel_by_hand(const Eigen::Matrix3d& q, RotationalState& state, ModelParameters& params) {
  const Eigen::Vector3d moments(params.lambda, 1.0 + params.lambda * params.mu, 1.0);
  const Eigen::Vector3d moved = (q.transpose() * moments.asDiagonal() * q).diagonal();
  const Eigen::Matrix3d a = device_matrix(params.gamma_rad, params.alpha_rad, params.beta_rad);
  params.lambda = moved[0] / moved[2];
  params.mu = (moved[1] - moved[2]) / moved[0];
  params.p_seed = q.transpose() * (moments[0] * params.p_seed) / moved[0];
  const Eigen::Vector3d angles = device_angles_from_matrix(a * q);
  params.gamma_rad = angles[0];
  params.alpha_rad = angles[1];
  params.beta_rad = angles[2];
  state.omega_body_rad_s = q.transpose() * state.omega_body_rad_s;
  state.q_body_to_teme = matrix_to_quaternion(quaternion_to_matrix(state.q_body_to_teme) * q);
}

// A relabelled description of the same motion predicts the same measurements, and the
// canonical labelling has A close to the identity.
TEST(BodyFrameConvention, RelabellingLeavesTheMeasurementsUnchanged) {
  const test::ExampleSession& s = example();
  const std::vector<double> times(s.times_s.begin(), s.times_s.begin() + 200);
  const MeasurementModel model(s.environment, times);
  Eigen::Matrix3Xd reference;
  model.predict(s.truth.state, s.truth.parameters, reference);
  // Non-canonical descriptions: the truth seen through a relabelling Pᵀ, built by hand.
  std::vector<Eigen::Matrix3d> relabels;
  relabels.push_back(Eigen::Vector3d(1, -1, -1).asDiagonal());
  relabels.push_back(Eigen::Vector3d(-1, 1, -1).asDiagonal());
  Eigen::Matrix3d cyclic;
  cyclic << 0, 0, 1, 1, 0, 0, 0, 1, 0;
  relabels.push_back(cyclic);
  Eigen::Matrix3d odd;
  odd << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  relabels.push_back(odd);
  for (const Eigen::Matrix3d& q : relabels) {
    ASSERT_NEAR(q.determinant(), 1.0, 1e-15);
    RotationalState state = s.truth.state;
    ModelParameters params = s.truth.parameters;
    relabel_by_hand(q, state, params);
    Eigen::Matrix3Xd relabelled;
    model.predict(state, params, relabelled);
    EXPECT_LT((relabelled - reference).cwiseAbs().maxCoeff(), 0.05);  // nT: integration accuracy
    // Back to the canonical labelling.
    const Eigen::Matrix3d p = canonicalise_body_frame(state, params);
    EXPECT_LT((p - q.transpose()).norm(), 1e-12);
    EXPECT_NEAR(params.lambda, s.truth.parameters.lambda, 1e-12);
    EXPECT_NEAR(params.mu, s.truth.parameters.mu, 1e-12);
    EXPECT_NEAR(params.gamma_rad, s.truth.parameters.gamma_rad, 1e-12);
    EXPECT_NEAR(params.alpha_rad, s.truth.parameters.alpha_rad, 1e-12);
    EXPECT_NEAR(params.beta_rad, s.truth.parameters.beta_rad, 1e-12);
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(params.p_seed[i], s.truth.parameters.p_seed[i], 1e-18);
      EXPECT_NEAR(state.omega_body_rad_s[i], s.truth.state.omega_body_rad_s[i], 1e-15);
    }
    EXPECT_NEAR(std::abs(state.q_body_to_teme.dot(s.truth.state.q_body_to_teme)), 1.0, 1e-12);
  }
}

// A torque ramp about axis 2 travels with the relabelling: in a description whose axes are cycled
// (x2 becomes x1') or turned by 180° about x1 (x2' = −x2) the same torque is ε' = ±ε, ε̇' = ±ε̇
// about the relabelled axis, the measurements are the same, and canonicalise_body_frame() brings
// axis, ε and ε̇ back.
TEST(BodyFrameConvention, ATorqueRampMovesWithTheAxes) {
  const test::ExampleSession& s = example();
  const std::vector<double> times(s.times_s.begin(), s.times_s.begin() + 200);
  const MeasurementModel model(s.environment, times);
  ModelParameters truth = s.truth.parameters;
  truth.torque_axis = 2;
  truth.epsilon_rad_s2 = 3e-7;
  truth.epsilon_rate_rad_s3 = -2e-10;
  Eigen::Matrix3Xd reference;
  model.predict(s.truth.state, truth, reference);
  Eigen::Matrix3d cyclic;
  cyclic << 0, 0, 1, 1, 0, 0, 0, 1, 0;
  for (const Eigen::Matrix3d& q : {cyclic, Eigen::Matrix3d(Eigen::Vector3d(1, -1, -1).asDiagonal())}) {
    RotationalState state = s.truth.state;
    ModelParameters params = truth;
    relabel_by_hand(q, state, params);
    // M e2 = M Σ_j q(1, j) e_j': the axis j with q(1, j) = ±1.
    int j = 0;
    while (q(1, j) == 0.0) ++j;
    params.torque_axis = j + 1;
    params.epsilon_rad_s2 = q(1, j) * truth.epsilon_rad_s2;
    params.epsilon_rate_rad_s3 = q(1, j) * truth.epsilon_rate_rad_s3;
    Eigen::Matrix3Xd relabelled;
    model.predict(state, params, relabelled);
    EXPECT_LT((relabelled - reference).cwiseAbs().maxCoeff(), 0.05);  // nT: integration accuracy
    canonicalise_body_frame(state, params);
    EXPECT_EQ(params.torque_axis, 2);
    EXPECT_NEAR(params.epsilon_rad_s2, truth.epsilon_rad_s2, 1e-22);
    EXPECT_NEAR(params.epsilon_rate_rad_s3, truth.epsilon_rate_rad_s3, 1e-25);
    EXPECT_NEAR(params.lambda, truth.lambda, 1e-12);
  }
}

}  // namespace
}  // namespace magrec
