// The gyro as data in the fit (gyro_fusion.hpp, --use-gyro), on a simulated session of the example
// geometry with a weak magnetometer (2 µT noise, 15 min) and a gyro (0.05 deg/s noise, a constant
// bias of a few tenths of a deg/s) at the same times. Checked against the truth of the simulation:
// the parameters within 3 σ, the gyro's noise estimated within 10 % of the simulated one, its bias
// within 3 σ and with the σ of a mean (σ_g/√M) where the motion is well determined; the fused σ's
// no larger than the magnetometer's alone and the rates' several times smaller; the σ's
// against the spread of estimates over noise draws (a small Monte-Carlo).
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "example_session.hpp"
#include "magrec/core/error.hpp"
#include "magrec/frames/rotations.hpp"

namespace magrec {
namespace gyro_fusion_test {

constexpr double kDeg = 3.14159265358979323846 / 180.0;
constexpr double kGyroSigma = 0.05 * kDeg;  // rad/s per axis
const Eigen::Vector3d kGyroBias = Eigen::Vector3d(0.3, -0.2, 0.1) * kDeg;

struct FusionCase {
  test::ExampleSession session;
  Eigen::Matrix3Xd omega_gyro;  // at the session's times, device frame

  explicit FusionCase(std::uint64_t seed) : session(make(seed)) {
    session.model->predict_rates(session.truth.state, session.truth.parameters, omega_gyro);
    std::mt19937_64 rng(seed + 1);
    std::normal_distribution<double> normal(0.0, kGyroSigma);
    for (Eigen::Index k = 0; k < omega_gyro.cols(); ++k)
      for (int i = 0; i < 3; ++i) omega_gyro(i, k) += kGyroBias[i] + normal(rng);
  }
  static test::ExampleSession make(std::uint64_t seed) {
    test::ExampleSpec spec;
    spec.span_min = 15.0;
    spec.sigma_nT = 2000.0;
    spec.noise_seed = seed;
    return test::make_example_session(spec);
  }
  InitialGuess start() const {
    InitialGuess g = session.truth;
    g.state.q_body_to_teme = quaternion_multiply(g.state.q_body_to_teme,
                                                 quaternion_from_rotation_vector(Eigen::Vector3d(0.02, -0.01, 0.01)));
    g.state.omega_body_rad_s += Eigen::Vector3d(2e-4, -1e-4, 1e-4);
    return g;
  }
  FitResult fit_with(bool gyro, double sigma_rad_s = 0.0) const {
    FitOptions o;
    if (gyro)
      o.gyro = make_gyro_data(session.environment, session.times_s, omega_gyro, IntegratorOptions{}, sigma_rad_s);
    return fit(*session.model, session.h_nT, start(), o);
  }
};

double truth_of(const test::ExampleSession& s, int index) {
  const auto packed = pack_parameters(s.truth.state, s.truth.parameters);
  return packed[index];
}

TEST(GyroFusion, RecoversTheTruthTheGyroNoiseAndItsBias) {
  const FusionCase c(4242);
  const FitResult mag = c.fit_with(false);
  const FitResult fused = c.fit_with(true);
  ASSERT_TRUE(mag.converged) << mag.termination;
  ASSERT_TRUE(fused.converged) << fused.termination;
  ASSERT_TRUE(fused.gyro.used);
  EXPECT_FALSE(mag.gyro.used);
  EXPECT_EQ(fused.gyro.samples, static_cast<int>(c.session.times_s.size()));
  EXPECT_TRUE(fused.gyro.sigma_estimated);
  EXPECT_NEAR(fused.gyro.sigma_rad_s, kGyroSigma, 0.1 * kGyroSigma);
  EXPECT_DOUBLE_EQ(fused.gyro.sigma_rad_s, fused.gyro.residual_sigma_rad_s);
  EXPECT_NEAR(fused.gyro.weight_nT_per_rad_s, fused.sigma_nT / fused.gyro.sigma_rad_s,
              1e-3 * fused.gyro.weight_nT_per_rad_s);
  EXPECT_NEAR(fused.sigma_nT, 2000.0, 100.0);
  EXPECT_GE(fused.gyro.weight_passes, 2);
  const double m = static_cast<double>(fused.gyro.samples);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(fused.gyro.bias_rad_s[i], kGyroBias[i], 3.0 * fused.gyro.bias_sigma_rad_s[i]) << i;
    // At least the σ of a mean; the motion's uncertainty adds little.
    EXPECT_GE(fused.gyro.bias_sigma_rad_s[i], 0.999 * fused.gyro.sigma_rad_s / std::sqrt(m)) << i;
    EXPECT_LE(fused.gyro.bias_sigma_rad_s[i], 3.0 * fused.gyro.sigma_rad_s / std::sqrt(m)) << i;
    EXPECT_NEAR(fused.gyro.rms_rad_s[i], kGyroSigma, 0.15 * kGyroSigma) << i;
  }
  ASSERT_EQ(fused.free_indices, mag.free_indices);
  ASSERT_EQ(fused.gyro.sigma_magnetometer_only.size(), fused.free_indices.size());
  for (std::size_t c_ = 0; c_ < fused.free_indices.size(); ++c_) {
    const int j = fused.free_indices[c_];
    const std::string name = fused.parameter_order[c_];
    if (j > kTheta3) {
      EXPECT_NEAR(fused.value[j], truth_of(c.session, j), 3.0 * fused.sigma[j]) << name;
    }
    EXPECT_LE(fused.sigma[j], mag.sigma[j] * 1.001) << name;
    // The magnetometer-only σ's of the fused fit are those of the plain fit (both at nearly the
    // same point, with nearly the same σ_nT).
    EXPECT_NEAR(fused.gyro.sigma_magnetometer_only[c_], mag.sigma[j], 0.05 * mag.sigma[j]) << name;
  }
  // The attitude at t1, within 3 σ of the truth in each body axis.
  Quaternion4 dq = quaternion_multiply(quaternion_conjugate(c.session.truth.state.q_body_to_teme),
                                       fused.initial_state.q_body_to_teme);
  if (dq[0] < 0.0) dq = -dq;
  const Eigen::Vector3d d = 2.0 * dq.tail<3>();  // the small body-frame rotation vector
  for (int i = 0; i < 3; ++i) EXPECT_LE(std::abs(d[i]), 3.0 * fused.sigma[kTheta1 + i]) << i;
  // The rates: the gyro determines them far better than 2 µT of magnetometer noise does.
  for (int j = kOmega1; j <= kOmega3; ++j) EXPECT_LT(fused.sigma[j], 0.5 * mag.sigma[j]) << j;
}

TEST(GyroFusion, AGivenGyroSigmaIsKept) {
  const FusionCase c(4242);
  const FitResult fused = c.fit_with(true, kGyroSigma);
  ASSERT_TRUE(fused.converged) << fused.termination;
  EXPECT_FALSE(fused.gyro.sigma_estimated);
  EXPECT_DOUBLE_EQ(fused.gyro.sigma_rad_s, kGyroSigma);
  EXPECT_NEAR(fused.gyro.residual_sigma_rad_s, kGyroSigma, 0.1 * kGyroSigma);
  EXPECT_NEAR(fused.gyro.weight_nT_per_rad_s, fused.sigma_nT / kGyroSigma, 1e-3 * fused.gyro.weight_nT_per_rad_s);
}

// The fused σ's against the spread of the estimates over noise draws of both sensors: Σ z² over
// the draws is χ² with as many degrees of freedom when the σ's are right. (Measured over 60
// draws: 47-72 for ω, λ, μ and the gyro bias, and 47-65 for the magnetometer alone.)
TEST(GyroFusion, FormalSigmasMatchTheSpreadOverNoiseDraws) {
  constexpr int kDraws = 40;
  const std::array<int, 5> checked{kOmega1, kOmega2, kOmega3, kLambda, kMu};
  std::array<double, 5> z2{};
  Eigen::Vector3d z2_bias = Eigen::Vector3d::Zero();
  for (int d = 0; d < kDraws; ++d) {
    const FusionCase c(9000 + static_cast<std::uint64_t>(d));
    const FitResult r = c.fit_with(true);
    ASSERT_TRUE(r.converged) << d << ": " << r.termination;
    for (std::size_t k = 0; k < checked.size(); ++k) {
      const int j = checked[k];
      z2[k] += std::pow((r.value[j] - truth_of(c.session, j)) / r.sigma[j], 2);
    }
    z2_bias += ((r.gyro.bias_rad_s - kGyroBias).array() / r.gyro.bias_sigma_rad_s.array()).square().matrix();
  }
  // [20.7, 66.8]: the 0.5 % and 99.5 % points of χ² with 40 degrees of freedom.
  const auto check = [](double sum, const std::string& what) {
    EXPECT_GT(sum, 20.7) << what;
    EXPECT_LT(sum, 66.8) << what;
    std::cout << "[ info ] " << what << ": sum z^2 " << sum << " over " << kDraws << " draws\n";
  };
  for (std::size_t k = 0; k < checked.size(); ++k)
    check(z2[k], fit_parameter_names()[static_cast<std::size_t>(checked[k])]);
  for (int i = 0; i < 3; ++i) check(z2_bias[i], fmt::format("gyro bias {}", i + 1));
}

TEST(GyroFusion, RefusesGyroDataThatCannotBeUsed) {
  const FusionCase c(4242);
  const Eigen::Matrix3Xd one = c.omega_gyro.leftCols(1);
  EXPECT_THROW(make_gyro_data(c.session.environment, {0.0}, one, IntegratorOptions{}), InputError);
  EXPECT_THROW(make_gyro_data(c.session.environment, c.session.times_s, c.omega_gyro, IntegratorOptions{}, -1.0),
               InputError);
  Eigen::Matrix3Xd bad = c.omega_gyro;
  bad(1, 3) = std::nan("");
  EXPECT_THROW(make_gyro_data(c.session.environment, c.session.times_s, bad, IntegratorOptions{}), InputError);
  EXPECT_THROW(make_gyro_data(c.session.environment, {0.0, 1.0, 2.0}, c.omega_gyro, IntegratorOptions{}), InputError);
  // Another t1 than the magnetometer's.
  const std::vector<double> later{0.0, 10.0, 20.0};
  auto shifted = std::make_shared<SessionEnvironment>(
      Sgp4(read_tle_file(std::string(MAGREC_TEST_DATA_DIR) + "/estimate/aist-2013-05-16-synthetic.tle").front()),
      IgrfModel::igrf14(), c.session.environment->t1().plus_seconds(5.0), 100.0);
  FitOptions o;
  o.gyro = make_gyro_data(shifted, later, c.omega_gyro.leftCols(3), IntegratorOptions{});
  EXPECT_THROW(fit(*c.session.model, c.session.h_nT, c.start(), o), InputError);
}

}  // namespace gyro_fusion_test
}  // namespace magrec
