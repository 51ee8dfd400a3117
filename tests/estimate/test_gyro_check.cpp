// The gyro comparison (issue 14, item 2a) against the analytic torque-free motion of an
// axisymmetric body: I = (2, 2, 1) (λ = 2, μ = 0.5) spins about axis 3 at ω3 while (ω1, ω2)
// turns at Ω = (I3 − I1)/I1 · ω3 = −ω3/2 in the body frame (ω̇1 = μ ω2 ω3, ω̇2 = −ω3 ω1 / 2).
// A synthetic gyro in the device frame (A of a known misalignment) with a known bias and white
// noise must give that bias back and an RMS at the noise. Units: rad/s, s.
#include <cmath>
#include <random>

#include <gtest/gtest.h>

#include "dynamics/analytic_environment.hpp"
#include "magrec/core/error.hpp"
#include "magrec/dynamics/device_matrix.hpp"
#include "magrec/estimate/gyro_check.hpp"

namespace magrec {
namespace {

TEST(GyroCheck, RecoversTheGyroBiasAndNoiseAgainstTheAnalyticAxisymmetricSpin) {
  auto env = std::make_shared<test::ConstantEnvironment>(Eigen::Vector3d(7000, 0, 0), Eigen::Vector3d(0, 0, 30000));
  ModelParameters p;
  p.lambda = 2.0;
  p.mu = 0.5;
  p.gravity_gradient_torque = false;
  p.gamma_rad = 0.02;
  p.alpha_rad = -0.03;
  p.beta_rad = 0.05;
  RotationalState s0;
  s0.omega_body_rad_s = Eigen::Vector3d(0.05, -0.02, 0.8);  // ~46 deg/s about axis 3
  s0.q_body_to_teme = Eigen::Vector4d(0.3, -0.5, 0.7, 0.2).normalized();
  const double omega3 = s0.omega_body_rad_s[2], rate = 0.5 * omega3;
  const Eigen::Matrix3d a = device_matrix(p.gamma_rad, p.alpha_rad, p.beta_rad);
  const Eigen::Vector3d bias(0.01, -0.004, 0.002);  // rad/s
  const double noise = 0.002;                       // rad/s per axis
  std::mt19937_64 rng(3);
  std::normal_distribution<double> g(0.0, noise);
  std::vector<double> t;
  for (int k = 0; k < 1200; ++k) t.push_back(-5.0 + 0.5 * k);  // starts before t1: skipped
  Eigen::Matrix3Xd gyro(3, static_cast<Eigen::Index>(t.size()));
  for (std::size_t k = 0; k < t.size(); ++k) {
    const double c = std::cos(rate * t[k]), s = std::sin(rate * t[k]);
    const Eigen::Vector3d w_body(s0.omega_body_rad_s[0] * c + s0.omega_body_rad_s[1] * s,
                                 -s0.omega_body_rad_s[0] * s + s0.omega_body_rad_s[1] * c, omega3);
    gyro.col(static_cast<Eigen::Index>(k)) = a * w_body + bias + Eigen::Vector3d(g(rng), g(rng), g(rng));
  }
  const double span = 500.0;
  const GyroComparison c = compare_with_gyro(env, {}, span, s0, p, t, gyro);
  // Used: t in [0, 500] s, i.e. samples 10 .. 1010.
  ASSERT_EQ(c.times_s.size(), 1001u);
  EXPECT_EQ(c.used.front(), 10u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(c.bias_rad_s[i], bias[i], 4.0 * noise / std::sqrt(1001.0)) << i;
    EXPECT_NEAR(c.rms_rad_s[i], noise, 0.1 * noise) << i;
  }
}

TEST(GyroCheck, RefusesAGyroOutsideTheFittedInterval) {
  auto env = std::make_shared<test::ConstantEnvironment>(Eigen::Vector3d(7000, 0, 0), Eigen::Vector3d(0, 0, 30000));
  const std::vector<double> t{600.0, 601.0, 602.0};
  EXPECT_THROW(compare_with_gyro(env, {}, 500.0, RotationalState{}, ModelParameters{}, t, Eigen::Matrix3Xd::Zero(3, 3)),
               InputError);
}

}  // namespace
}  // namespace magrec
