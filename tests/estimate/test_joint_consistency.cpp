// The agreement test of a joint fit's sessions (joint_consistency.hpp) on simulated sessions of
// the example geometry: over independent noise draws of sessions that do share λ, μ, γ, α, β, the
// statistic ΔΦ/σ² behaves as χ²_ν (its mean ν within its sampling error, no draw suspect); one
// session of another body (λ 1.226 → 1.30) makes the joint fit suspect, and the reason names it.
#include <gtest/gtest.h>

#include <cmath>
#include <iostream>

#include "example_session.hpp"
#include "magrec/core/error.hpp"
#include "magrec/estimate/joint_consistency.hpp"
#include "magrec/frames/rotations.hpp"

namespace magrec {
// Helpers under a name of their own (a unity build compiles several test files together).
namespace joint_consistency_test {

test::ExampleSession consistency_session(int variant, std::uint64_t seed, double lambda = 1.226) {
  test::ExampleSpec spec;
  spec.span_min = 15.0;
  spec.sigma_nT = 100.0;
  spec.noise_seed = seed;
  spec.lambda = lambda;
  if (variant % 2 == 1) {
    spec.omega_rad_s = Eigen::Vector3d(-0.03, 0.025, 0.045);
    spec.quaternion = Eigen::Vector4d(0.1, 0.6, -0.3, 0.7);
  }
  return test::make_example_session(spec);
}

// Each session fitted alone from near its truth, then jointly from those fits; the test.
JointConsistency consistency_of(const std::vector<test::ExampleSession>& examples,
                                JointFitResult* joint_out = nullptr) {
  std::vector<JointSession> sessions;
  std::vector<SeparateFit> separate;
  for (std::size_t k = 0; k < examples.size(); ++k) {
    const test::ExampleSession& e = examples[k];
    InitialGuess start = e.truth;
    start.state.q_body_to_teme = quaternion_multiply(
        e.truth.state.q_body_to_teme, quaternion_from_rotation_vector(Eigen::Vector3d(0.01, -0.01, 0.01)));
    const FitResult alone = fit(*e.model, e.h_nT, start);
    EXPECT_TRUE(alone.converged) << alone.termination;
    separate.push_back(SeparateFit{alone.phi_nT2, alone.degrees_of_freedom, alone.sigma_nT});
    sessions.push_back(JointSession{"s" + std::to_string(k + 1),
                                    std::make_shared<MeasurementForwardModel>(*e.model),
                                    e.h_nT,
                                    InitialGuess{alone.initial_state, alone.parameters},
                                    {},
                                    {}});
  }
  const JointFitResult joint = joint_fit(sessions);
  EXPECT_TRUE(joint.converged) << joint.termination;
  if (joint_out != nullptr) *joint_out = joint;
  return joint_consistency(joint, separate);
}

TEST(JointConsistency, SessionsThatShareTheParametersPassAndTheStatisticIsChiSquare) {
  constexpr int kDraws = 12;
  double sum = 0.0, nu = 0.0;
  int suspect = 0;
  for (int draw = 0; draw < kDraws; ++draw) {
    const auto seed = static_cast<std::uint64_t>(5000 + 10 * draw);
    std::vector<test::ExampleSession> examples;
    examples.push_back(consistency_session(0, seed));
    examples.push_back(consistency_session(1, seed + 1));
    const JointConsistency c = consistency_of(examples);
    EXPECT_EQ(c.degrees_of_freedom, 5.0);  // λ, μ, γ, α, β shared by 2 sessions
    EXPECT_GT(c.statistic, 0.0);
    sum += c.statistic;
    nu = c.degrees_of_freedom;
    suspect += c.suspect ? 1 : 0;
  }
  const double mean = sum / kDraws;
  // χ²_ν has mean ν and variance 2ν: the mean of 12 draws within 3 standard errors of ν.
  EXPECT_LT(std::abs(mean - nu), 3.0 * std::sqrt(2.0 * nu / kDraws)) << "mean statistic " << mean;
  EXPECT_EQ(suspect, 0);
  std::cout << "mean of Delta Phi / sigma^2 over " << kDraws << " draws: " << mean << " (chi-square mean " << nu
            << ")\n";
}

TEST(JointConsistency, ASessionOfAnotherBodyMakesTheJointFitSuspect) {
  JointFitResult joint;
  std::vector<test::ExampleSession> examples;
  examples.push_back(consistency_session(0, 77));
  examples.push_back(consistency_session(1, 78));
  examples.push_back(consistency_session(0, 79, 1.30));
  const JointConsistency c = consistency_of(examples, &joint);
  EXPECT_TRUE(c.suspect);
  EXPECT_LT(c.p_value, 1e-6);
  EXPECT_EQ(c.degrees_of_freedom, 10.0);
  EXPECT_NE(c.reason.find("disagree"), std::string::npos) << c.reason;
  EXPECT_NE(c.reason.find("s3"), std::string::npos) << c.reason;
  ASSERT_EQ(c.sigma_ratio.size(), 3u);
  EXPECT_GT(c.sigma_ratio[2], c.sigma_ratio[0]);
  EXPECT_THROW(joint_consistency(joint, {}), InputError);
  std::cout << c.reason << "\n";
}

}  // namespace joint_consistency_test
}  // namespace magrec
