// The example geometry of the estimation tests and benchmarks: the synthetic Aist-like TLE,
// t1 = 2013-05-16T20:25:29Z, a span and sampling like the seed's session (5-10 s steps), truth
// parameters like the seed's estimates, and simulated readings made with MeasurementModel::predict
// plus a constant bias and Gaussian noise from std::mt19937_64 (nT, device frame D; s since t1).
#pragma once

#include <Eigen/Core>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "magrec/dynamics/measurement_model.hpp"
#include "magrec/environment/session_environment.hpp"
#include "magrec/estimate/fit.hpp"
#include "magrec/field/igrf.hpp"
#include "magrec/orbit/sgp4.hpp"
#include "magrec/orbit/tle.hpp"

namespace magrec::test {

struct ExampleSession {
  std::shared_ptr<const SessionEnvironment> environment;
  std::vector<double> times_s;
  std::unique_ptr<MeasurementModel> model;
  InitialGuess truth;
  Eigen::Vector3d bias_nT;
  double sigma_nT = 0.0;
  Eigen::Matrix3Xd h_nT;  // simulated readings
};

struct ExampleSpec {
  double span_min = 214.4;
  double step_min_s = 5.0, step_max_s = 10.0;  // segments of 10 min alternate between the two
  double sigma_nT = 817.0;
  Eigen::Vector3d bias_nT = Eigen::Vector3d(1.0e5, -6.0e4, 3.0e4);    // hard-iron-like offsets
  Eigen::Vector3d omega_rad_s = Eigen::Vector3d(0.02, -0.035, 0.05);  // |ω| = 3.7 deg/s
  Eigen::Vector4d quaternion = Eigen::Vector4d(0.5, -0.3, 0.7, 0.2);  // normalised below
  double lambda = 1.226, mu = 0.306, gamma = 0.024, alpha = 0.160, beta = -0.191;
  Eigen::Vector3d p_seed = Eigen::Vector3d(5e-5, -3e-5, 4e-5);
  int torque_axis = 0;               // a constant body torque about this axis (0: none) ...
  double epsilon_rad_s2 = 0.0;       // ... as torque / I_k at t1
  double epsilon_rate_rad_s3 = 0.0;  // ... changing at this rate (a torque ramp)
  std::uint64_t noise_seed = 20130516;
};

inline ExampleSession make_example_session(const ExampleSpec& spec = {}) {
  const std::string tle_path = std::string(MAGREC_TEST_DATA_DIR) + "/estimate/aist-2013-05-16-synthetic.tle";
  const std::vector<Tle> sets = read_tle_file(tle_path);
  const UtcInstant t1 = UtcInstant::parse("2013-05-16T20:25:29Z");
  ExampleSession s;
  const double span_s = spec.span_min * 60.0;
  for (double t = 0.0; t <= span_s + 1e-9;) {
    s.times_s.push_back(t);
    const bool fine = static_cast<int>(t / 600.0) % 2 == 0;
    t += fine ? spec.step_min_s : spec.step_max_s;
  }
  s.environment = std::make_shared<SessionEnvironment>(Sgp4(sets.front()), IgrfModel::igrf14(), t1, s.times_s.back());
  s.model = std::make_unique<MeasurementModel>(s.environment, s.times_s);
  s.truth.state.omega_body_rad_s = spec.omega_rad_s;
  s.truth.state.q_body_to_teme = spec.quaternion.normalized();
  s.truth.parameters.lambda = spec.lambda;
  s.truth.parameters.mu = spec.mu;
  s.truth.parameters.gamma_rad = spec.gamma;
  s.truth.parameters.alpha_rad = spec.alpha;
  s.truth.parameters.beta_rad = spec.beta;
  s.truth.parameters.p_seed = spec.p_seed;
  s.truth.parameters.torque_axis = spec.torque_axis;
  s.truth.parameters.epsilon_rad_s2 = spec.epsilon_rad_s2;
  s.truth.parameters.epsilon_rate_rad_s3 = spec.epsilon_rate_rad_s3;
  s.bias_nT = spec.bias_nT;
  s.sigma_nT = spec.sigma_nT;
  s.model->predict(s.truth.state, s.truth.parameters, s.h_nT);
  std::mt19937_64 rng(spec.noise_seed);
  std::normal_distribution<double> normal(0.0, spec.sigma_nT);
  for (Eigen::Index k = 0; k < s.h_nT.cols(); ++k) {
    for (int i = 0; i < 3; ++i) s.h_nT(i, k) += spec.bias_nT[i] + normal(rng);
  }
  return s;
}

}  // namespace magrec::test
