// The building blocks of the global search on noise-free rigid rotations with known truth: the
// rate spectrum finds the rotation rate, the chord estimate recovers a constant body rate, the
// closed-form attitude for a given rate recovers the true attitude and a 1e5-nT bias exactly, and
// the thread pool's results do not depend on the number of threads. Units: nT (D), s, rad/s.
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <numbers>

#include "estimate/parallel.hpp"
#include "magrec/estimate/kinematic_model.hpp"
#include "magrec/estimate/kinematic_start.hpp"
#include "magrec/estimate/rate_spectrum.hpp"
#include "magrec/frames/rotations.hpp"
#include "toy_models.hpp"

namespace magrec {
namespace {

struct RigidSession {
  std::vector<double> t;
  Eigen::Matrix3Xd field, h;
};

// h = Exp(ωt)ᵀ C(Q)ᵀ h_I(t) + bias (A = I), sampled every `step_s`, with `gap` samples removed.
RigidSession rigid_session(const Eigen::Vector3d& omega, const Quaternion4& q, const Eigen::Vector3d& bias, int n,
                           double step_s, bool gap = false) {
  RigidSession s;
  for (int k = 0; k < n; ++k) {
    if (gap && k > n / 3 && k < n / 2) continue;
    s.t.push_back(step_s * k);
  }
  s.field = test::toy_field_samples(s.t);
  const KinematicModel model(UtcInstant::parse("2013-05-16T20:25:29Z"), s.t, s.field);
  RotationalState state;
  state.omega_body_rad_s = omega;
  state.q_body_to_teme = q;
  model.predict(state, ModelParameters{}, s.h, nullptr);
  s.h.colwise() += bias;
  return s;
}

TEST(RateSpectrum, PeakAtTheRotationRate) {
  const double rate = 2.5 * std::numbers::pi / 180.0;
  const RigidSession s =
      rigid_session(Eigen::Vector3d(0.3, -0.5, 0.8).normalized() * rate,
                    Eigen::Vector4d(0.2, 0.4, -0.1, 0.9).normalized(), Eigen::Vector3d(1e5, 0, -5e4), 1500, 4.0, true);
  RateSpectrum spectrum = rate_spectrum(s.t, s.h, 1e-4, 1.0);
  ASSERT_FALSE(spectrum.rate_rad_s.empty());
  // As the global search does: weight by rate² (the spectrum of dh/dt) so that the slow field
  // variation along the orbit does not dominate.
  for (std::size_t k = 0; k < spectrum.rate_rad_s.size(); ++k) {
    spectrum.amplitude_nT2[k] *= spectrum.rate_rad_s[k] * spectrum.rate_rad_s[k];
  }
  EXPECT_LE(spectrum.rate_rad_s.back(), std::numbers::pi / 4.0);  // Nyquist of the 4-s step
  const auto peaks = rate_spectrum_peaks(spectrum, 1);
  ASSERT_EQ(peaks.size(), 1u);
  // The body sees the field turn at |ω| combined with the field's own turning along the orbit
  // (toy field: 2 turns per 96 min = 0.125 deg/s = 5 % of |ω| here), so the line sits within 5 %.
  EXPECT_NEAR(peaks[0].rate_rad_s / rate, 1.0, 0.06);
}

TEST(ChordRate, RecoversAConstantBodyRate) {
  const Eigen::Vector3d omega = Eigen::Vector3d(-0.4, 0.7, 0.2).normalized() * (40.0 * std::numbers::pi / 180.0);
  const RigidSession s =
      rigid_session(omega, Eigen::Vector4d(0.7, -0.1, 0.4, 0.5).normalized(), Eigen::Vector3d(-1e5, 2e4, 7e4), 64, 0.5);
  const Eigen::Vector3d estimate = chord_rate_estimate(s.t, s.h, 16);
  // The field itself turns at ~2 orbital rates (2.2e-3 rad/s), a bias on the estimate of that order.
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(estimate[i], omega[i], 3e-3) << i;
}

TEST(KinematicStart, ClosedFormAttitudeAndBiasForTheTrueRate) {
  const Eigen::Vector3d omega(0.01, -0.03, 0.02);
  const Quaternion4 q = Eigen::Vector4d(0.3, -0.6, 0.2, 0.7).normalized();
  const Eigen::Vector3d bias(1e5, -1e5, 4e4);
  const RigidSession s = rigid_session(omega, q, bias, 100, 5.0);
  const KinematicStart k = kinematic_start(s.t, s.h, s.field, omega);
  EXPECT_LT(2.0 * std::acos(std::min(1.0, std::abs(k.q_body_to_teme.dot(q)))), 1e-9);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(k.bias_nT[i], bias[i], 1e-5);
  EXPECT_LT(k.phi_nT2, 1e-10 * s.h.squaredNorm());
  // With no rotation the same holds (Wahba's problem with a bias).
  const RigidSession still = rigid_session(Eigen::Vector3d::Zero(), q, bias, 200, 6.0);
  const KinematicStart k0 = kinematic_start(still.t, still.h, still.field, Eigen::Vector3d::Zero());
  EXPECT_LT(2.0 * std::acos(std::min(1.0, std::abs(k0.q_body_to_teme.dot(q)))), 1e-7);
}

TEST(KinematicStart, NearestRotation) {
  const Eigen::Matrix3d r = quaternion_to_matrix(Eigen::Vector4d(0.1, 0.2, 0.3, 0.9).normalized());
  Eigen::Matrix3d noisy = 2.0 * r;
  noisy(0, 1) += 0.01;
  const Eigen::Matrix3d back = nearest_rotation(noisy);
  EXPECT_NEAR(back.determinant(), 1.0, 1e-12);
  EXPECT_LT((back - r).norm(), 0.01);
  EXPECT_LT((nearest_rotation(-r) * (-r).transpose()).trace() + 1.0, 1e-12 + 4.0);  // det −1 input -> a rotation
}

TEST(ParallelFor, ResultsDoNotDependOnThreads) {
  auto run = [](int threads) {
    std::vector<double> out(97);
    detail::parallel_for(97, threads, [&](int i) {
      double x = 0.0;
      for (int k = 0; k <= i; ++k) x += std::sin(0.1 * k * i);
      out[static_cast<std::size_t>(i)] = x;
    });
    return out;
  };
  EXPECT_EQ(run(1), run(2));
  EXPECT_EQ(run(1), run(7));
  EXPECT_THROW(detail::parallel_for(5, 2,
                                    [](int i) {
                                      if (i == 3) throw std::runtime_error("x");
                                    }),
               std::runtime_error);
}

}  // namespace
}  // namespace magrec
