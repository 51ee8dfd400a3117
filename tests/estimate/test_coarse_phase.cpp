// The fit's coarse first phase (FitOptions::coarse_tolerance_factor: iterations on the model with
// looser integration tolerances, then the model itself from their minimum) and the two-entry
// evaluation cache it relies on: the coarse phase must not change the answer (checked against the
// same fit without it, from a far start), and the loosened model must be the same model to its
// looser tolerance.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <iostream>

#include "estimate/evaluation_cache.hpp"
#include "example_session.hpp"
#include "magrec/estimate/fit.hpp"
#include "magrec/estimate/forward_model.hpp"
#include "magrec/frames/rotations.hpp"
#include "toy_models.hpp"

namespace magrec {
namespace {

using detail::CachedEvaluation;
using detail::EvaluationCache;
using detail::kNumScalarBlocks;

CachedEvaluation entry_at(double value, bool full_jacobian) {
  CachedEvaluation e;
  e.q = Eigen::Vector4d(1.0, 0.0, 0.0, value);
  e.x = Eigen::Matrix<double, kNumScalarBlocks, 1>::Constant(value);
  e.h = Eigen::Matrix3Xd::Constant(3, 2, value);
  if (full_jacobian) e.jacobian = Eigen::MatrixXd::Constant(6, 15, value);
  else e.reduced = true;
  return e;
}

TEST(EvaluationCache, KeepsTheLastTwoEntriesAndFindsThemExactly) {
  EvaluationCache cache;
  const CachedEvaluation a = entry_at(1.0, false), b = entry_at(2.0, false), c = entry_at(3.0, false);
  EXPECT_EQ(cache.find(a.q, a.x), nullptr);
  cache.store(a);
  cache.store(b);
  ASSERT_NE(cache.find(a.q, a.x), nullptr);
  ASSERT_NE(cache.find(b.q, b.x), nullptr);
  EXPECT_EQ(cache.find(a.q, a.x)->h(0, 0), 1.0);
  EXPECT_EQ(cache.find(b.q, b.x)->h(0, 0), 2.0);
  // A point one ulp away is another point.
  Eigen::Matrix<double, kNumScalarBlocks, 1> near = b.x;
  near[5] = std::nextafter(near[5], 3.0);
  EXPECT_EQ(cache.find(b.q, near), nullptr);
  cache.store(c);  // replaces the older, a
  EXPECT_EQ(cache.find(a.q, a.x), nullptr);
  ASSERT_NE(cache.find(b.q, b.x), nullptr);
  ASSERT_NE(cache.find(c.q, c.x), nullptr);
  EXPECT_EQ(cache.find(c.q, c.x)->h(0, 0), 3.0);
}

TEST(EvaluationCache, HoldsOneFullJacobianAtATime) {
  EvaluationCache cache;
  const CachedEvaluation a = entry_at(1.0, true), b = entry_at(2.0, true), r = entry_at(3.0, false);
  cache.store(a);
  cache.store(b);  // a's 3N x 15 matrix is dropped with a
  EXPECT_EQ(cache.find(a.q, a.x), nullptr);
  ASSERT_NE(cache.find(b.q, b.x), nullptr);
  EXPECT_EQ(cache.find(b.q, b.x)->jacobian(5, 14), 2.0);
  cache.store(r);  // reduced rows beside a full Jacobian: both kept
  ASSERT_NE(cache.find(b.q, b.x), nullptr);
  ASSERT_NE(cache.find(r.q, r.x), nullptr);
}

const test::ExampleSession& example() {
  static const test::ExampleSession session = test::make_example_session();
  return session;
}

TEST(CoarsePhase, LoosenedModelIsTheModelToItsLooserTolerance) {
  const test::ExampleSession& s = example();
  const MeasurementForwardModel model(*s.model);
  const std::unique_ptr<ForwardModel> loose = model.loosened(1e4);
  ASSERT_NE(loose, nullptr);
  ASSERT_EQ(loose->times_s(), model.times_s());
  EXPECT_EQ(loose->t1().seconds_since(model.t1()), 0.0);
  Eigen::Matrix3Xd h, h_loose;
  model.predict(s.truth.state, s.truth.parameters, h, nullptr);
  loose->predict(s.truth.state, s.truth.parameters, h_loose, nullptr);
  // The model error scales with the tolerance (measurement_model.hpp: ≤ 1e-4 nT here at the
  // defaults): ≤ 1 nT at 1e4 times looser, against |h| ~ 3e4 nT, yet not the same integration.
  const double worst_nT = (h - h_loose).cwiseAbs().maxCoeff();
  EXPECT_GT(worst_nT, 0.0);
  EXPECT_LT(worst_nT, 1.0);
  // A model without an integration knob has no loosened variant.
  const test::LinearToyModel toy(10, 1);
  EXPECT_EQ(toy.loosened(1e4), nullptr);
}

// The truth moved by ±2 formal σ per free parameter, alternating (bench_estimate.cpp's far
// start: Φ about 750 times its minimum).
InitialGuess far_start(const test::ExampleSession& s, const FitResult& at_truth) {
  auto x = pack_parameters(s.truth.state, s.truth.parameters);
  InitialGuess g = s.truth;
  Eigen::Vector3d dtheta = Eigen::Vector3d::Zero();
  int c = 0;
  for (int j = 0; j < kNumFitParameters; ++j) {
    if (!at_truth.free[static_cast<std::size_t>(j)]) continue;
    const double shift = (c++ % 2 == 0 ? 2.0 : -2.0) * at_truth.sigma[static_cast<std::size_t>(j)];
    if (j < 3) dtheta[j] = shift;
    else x[j] += shift;
  }
  unpack_parameters(x, g.state, g.parameters);
  g.state.q_body_to_teme = quaternion_multiply(s.truth.state.q_body_to_teme, quaternion_from_rotation_vector(dtheta));
  return g;
}

TEST(CoarsePhase, GivesTheSameFitAsTheModelAlone) {
  const test::ExampleSession& s = example();
  FitOptions plain;
  plain.coarse_tolerance_factor = 1.0;
  const FitResult at_truth = fit(*s.model, s.h_nT, s.truth, plain);
  const InitialGuess start = far_start(s, at_truth);
  const FitResult alone = fit(*s.model, s.h_nT, start, plain);
  const FitResult coarse = fit(*s.model, s.h_nT, start, FitOptions{});
  ASSERT_TRUE(alone.converged) << alone.termination;
  ASSERT_TRUE(coarse.converged) << coarse.termination;
  EXPECT_NEAR(coarse.phi_nT2, alone.phi_nT2, 1e-9 * alone.phi_nT2);
  double worst_sigmas = 0.0;
  for (int j = 0; j < kNumFitParameters; ++j) {
    const auto k = static_cast<std::size_t>(j);
    if (!alone.free[k]) continue;
    worst_sigmas = std::max(worst_sigmas, std::abs(coarse.value[k] - alone.value[k]) / alone.sigma[k]);
    EXPECT_NEAR(coarse.value[k], alone.value[k], 1e-3 * alone.sigma[k]) << fit_parameter_names()[k];
    EXPECT_NEAR(coarse.sigma[k], alone.sigma[k], 1e-6 * alone.sigma[k]) << fit_parameter_names()[k];
  }
  std::cout << "coarse phase: " << coarse.iterations << " iterations in all against " << alone.iterations
            << " without; largest difference " << worst_sigmas << " sigma; Phi relative difference "
            << std::abs(coarse.phi_nT2 - alone.phi_nT2) / alone.phi_nT2 << "\n";
  // Both reach the truth's own minimum.
  EXPECT_NEAR(coarse.phi_nT2, at_truth.phi_nT2, 1e-9 * at_truth.phi_nT2);
}

// The fine phase after the coarse one ends without a trial step when Ceres' next step would lower
// Φ by no more than the function tolerance, by that step's own linear model (fit.cpp,
// predicted_first_step_decrease). Checked independently: Ceres' own criteria, run on from that
// point, find nothing to gain.
TEST(CoarsePhase, FinishWithoutATrialStepIsAMinimumByCeresOwnCriteria) {
  const test::ExampleSession& s = example();
  FitOptions plain;
  plain.coarse_tolerance_factor = 1.0;
  const FitResult at_truth = fit(*s.model, s.h_nT, s.truth, plain);
  const FitResult coarse = fit(*s.model, s.h_nT, far_start(s, at_truth), FitOptions{});
  ASSERT_TRUE(coarse.converged) << coarse.termination;
  // The finish without a trial step was taken (otherwise this test would check nothing new).
  EXPECT_NE(coarse.termination.find("the next step would lower the cost"), std::string::npos) << coarse.termination;
  const FitResult on = fit(*s.model, s.h_nT, InitialGuess{coarse.initial_state, coarse.parameters}, plain);
  ASSERT_TRUE(on.converged) << on.termination;
  EXPECT_GE(on.phi_nT2, coarse.phi_nT2 * (1.0 - 1e-9));
  for (int j = 0; j < kNumFitParameters; ++j) {
    const auto k = static_cast<std::size_t>(j);
    if (!on.free[k]) continue;
    EXPECT_NEAR(on.value[k], coarse.value[k], 1e-3 * on.sigma[k]) << fit_parameter_names()[k];
  }
}

}  // namespace
}  // namespace magrec
