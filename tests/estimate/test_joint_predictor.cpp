// JointFitOptions::predictor (joint_predictor.hpp): a predictor that evaluates the sessions
// elsewhere — here, as a stand-in for the MPI ranks, on copies of the points packed to doubles and
// unpacked again, in reverse order, on its own models — gives the threaded joint fit bit for bit,
// and is asked once per evaluation for every session; pack_joint_point / unpack_joint_point
// copy every field exactly. Sessions: the example geometry (example_session.hpp), 20 minutes.
#include <gtest/gtest.h>

#include <memory>
#include <vector>

#include "example_session.hpp"
#include "magrec/estimate/joint_fit.hpp"
#include "magrec/estimate/joint_predictor.hpp"
#include "magrec/frames/rotations.hpp"

namespace magrec {
// Helpers under a name of their own (a unity build compiles several test files together).
namespace joint_predictor_test {

// Evaluates each wanted session on its own model from the packed point, last session first.
class RepackingPredictor final : public JointSessionPredictor {
 public:
  explicit RepackingPredictor(std::vector<std::shared_ptr<const ForwardModel>> models) : models_(std::move(models)) {}
  void predict(const std::vector<char>& wanted, const std::vector<JointSessionPoint>& points,
               std::vector<JointSessionPrediction>& out) override {
    ++calls;
    for (std::size_t k = models_.size(); k-- > 0;) {
      if (!wanted[k]) continue;
      const auto packed = pack_joint_point(points[k]);
      predict_joint_session(*models_[k], unpack_joint_point(packed.data()), out[k]);
      ++integrations;
    }
  }
  int calls = 0, integrations = 0;

 private:
  std::vector<std::shared_ptr<const ForwardModel>> models_;
};

}  // namespace joint_predictor_test

TEST(JointPredictor, PackingCopiesEveryField) {
  JointSessionPoint p;
  p.state.omega_body_rad_s = Eigen::Vector3d(0.1, -0.2, 1.0 / 3.0);
  p.state.q_body_to_teme = Eigen::Vector4d(0.5, -0.5, 0.5, std::nextafter(0.5, 1.0));
  p.params.lambda = 1.226;
  p.params.mu = 0.306;
  p.params.p_seed = Eigen::Vector3d(5e-5, -3e-5, 4e-5);
  p.params.gamma_rad = 0.024;
  p.params.alpha_rad = 0.16;
  p.params.beta_rad = -0.191;
  p.params.epsilon_rad_s2 = 1e-7;
  p.params.epsilon_rate_rad_s3 = -2e-11;
  p.params.torque_axis = 3;
  p.params.gravity_gradient_torque = false;
  const JointSessionPoint q = unpack_joint_point(pack_joint_point(p).data());
  EXPECT_TRUE(q.state.omega_body_rad_s == p.state.omega_body_rad_s);
  EXPECT_TRUE(q.state.q_body_to_teme == p.state.q_body_to_teme);
  EXPECT_EQ(q.params.lambda, p.params.lambda);
  EXPECT_EQ(q.params.mu, p.params.mu);
  EXPECT_TRUE(q.params.p_seed == p.params.p_seed);
  EXPECT_EQ(q.params.gamma_rad, p.params.gamma_rad);
  EXPECT_EQ(q.params.alpha_rad, p.params.alpha_rad);
  EXPECT_EQ(q.params.beta_rad, p.params.beta_rad);
  EXPECT_EQ(q.params.epsilon_rad_s2, p.params.epsilon_rad_s2);
  EXPECT_EQ(q.params.epsilon_rate_rad_s3, p.params.epsilon_rate_rad_s3);
  EXPECT_EQ(q.params.torque_axis, 3);
  EXPECT_FALSE(q.params.gravity_gradient_torque);
}

TEST(JointPredictor, GivesTheThreadedFitBitForBit) {
  std::vector<test::ExampleSession> examples;
  std::vector<JointSession> sessions;
  std::vector<std::shared_ptr<const ForwardModel>> own_models;
  for (int v = 0; v < 2; ++v) {
    test::ExampleSpec spec;
    spec.span_min = 20.0;
    spec.sigma_nT = 100.0;
    spec.noise_seed = 2000 + static_cast<std::uint64_t>(v);
    if (v == 1) {
      spec.omega_rad_s = Eigen::Vector3d(-0.03, 0.025, 0.045);
      spec.quaternion = Eigen::Vector4d(0.1, 0.6, -0.3, 0.7);
    }
    examples.push_back(test::make_example_session(spec));
  }
  for (const test::ExampleSession& s : examples) {
    InitialGuess start = s.truth;
    start.state.q_body_to_teme = quaternion_multiply(
        s.truth.state.q_body_to_teme, quaternion_from_rotation_vector(Eigen::Vector3d(0.01, -0.02, 0.0)));
    start.parameters.lambda += 0.01;
    start.parameters.gamma_rad = start.parameters.alpha_rad = start.parameters.beta_rad = 0.0;
    sessions.push_back(JointSession{"", std::make_shared<MeasurementForwardModel>(*s.model), s.h_nT, start, {}, {}});
    own_models.push_back(std::make_shared<MeasurementForwardModel>(*s.model));
  }
  JointFitOptions options;
  options.threads = 2;
  const JointFitResult threaded = joint_fit(sessions, options);
  auto predictor = std::make_shared<joint_predictor_test::RepackingPredictor>(own_models);
  options.threads = 1;
  options.predictor = predictor;
  const JointFitResult elsewhere = joint_fit(sessions, options);
  ASSERT_TRUE(threaded.converged) << threaded.termination;
  EXPECT_GT(predictor->calls, threaded.iterations);
  EXPECT_EQ(predictor->integrations, 2 * predictor->calls);
  EXPECT_EQ(threaded.iterations, elsewhere.iterations);
  EXPECT_EQ(threaded.phi_nT2, elsewhere.phi_nT2);
  EXPECT_TRUE(threaded.shared_value == elsewhere.shared_value);
  EXPECT_TRUE(threaded.shared_sigma == elsewhere.shared_sigma);
  EXPECT_TRUE(threaded.covariance == elsewhere.covariance);
  for (std::size_t k = 0; k < 2; ++k) {
    EXPECT_TRUE(threaded.sessions[k].initial_state.q_body_to_teme ==
                elsewhere.sessions[k].initial_state.q_body_to_teme);
    EXPECT_TRUE(threaded.sessions[k].value == elsewhere.sessions[k].value);
    EXPECT_TRUE(threaded.sessions[k].residual_nT == elsewhere.sessions[k].residual_nT);
  }
}

}  // namespace magrec
