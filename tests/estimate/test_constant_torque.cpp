// The constant body-frame torque of FitOptions::torque_axis (issue 14.3) in the fit, on a session
// like SUCHAI-3's: 30 min at 1 s, a 56 deg/s spin about x2 with a little nutation, SUCHAI-3's CAD
// inertia ratios (λ = I1/I3 = 5.598, μ = (I2 − I3)/I1 = 0.8227 from diag(0.038479, 0.038529,
// 0.006874) kg m²; the rounded 5.6, 0.82 would make x2 the intermediate axis, I2 < I1, and the spin
// unstable), 300 nT noise, and a torque about x2 of ε = 2.15e-7 rad/s² (8.3e-9 N·m with I2), a
// phase lag ε t²/2 = 20° after 30 minutes. Checked: ε and every other parameter recovered within
// 3σ from a start with ε = 0; the same data fitted without the torque leave residuals far above
// the noise; the profile of Φ in ε has the width of its formal σ; and without the option nothing
// about ε appears in the fit or the report. The torque ramp (FitOptions::torque_rate, ε + ε̇ t) on
// the same session with a changing torque: ε and ε̇ recovered within 3σ, the profile of Φ in ε̇ has
// the width of its formal σ, a constant torque alone leaves the residuals above the noise, and
// the report carries ε̇ back through --initial. Units: nT (D), rad, rad/s, rad/s², rad/s³, s since t1.
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <algorithm>
#include <cmath>
#include <iostream>
#include <numbers>

#include "example_session.hpp"
#include "magrec/estimate/fit.hpp"
#include "magrec/frames/rotations.hpp"
#include "magrec/io/report_json.hpp"

namespace magrec {
namespace {

constexpr double kDeg = std::numbers::pi / 180.0;
constexpr double kTrueEpsilon = 2.15e-7;  // rad/s²: 2 × 20° / (1800 s)²

const test::ExampleSession& spinner() {
  static const test::ExampleSession session = [] {
    test::ExampleSpec spec;
    spec.span_min = 30.0;
    spec.step_min_s = spec.step_max_s = 1.0;
    spec.sigma_nT = 300.0;
    spec.omega_rad_s = Eigen::Vector3d(0.8, 56.0, -0.6) * kDeg;
    spec.lambda = 5.598;
    spec.mu = 0.8227;
    spec.gamma = 0.02;
    spec.alpha = -0.03;
    spec.beta = 0.01;
    spec.p_seed = Eigen::Vector3d(1e-5, -5e-6, 8e-6);
    spec.torque_axis = 2;
    spec.epsilon_rad_s2 = kTrueEpsilon;
    return test::make_example_session(spec);
  }();
  return session;
}

// The truth with ε started at 0 (what a fit of real data starts from).
InitialGuess start_without_epsilon() {
  InitialGuess g = spinner().truth;
  g.parameters.epsilon_rad_s2 = 0.0;
  g.parameters.torque_axis = 0;  // the fit's options give the axis
  return g;
}

FitOptions with_torque() {
  FitOptions o;
  o.torque_axis = 2;
  return o;
}

const FitResult& torque_fit() {
  static const FitResult r = fit(*spinner().model, spinner().h_nT, start_without_epsilon(), with_torque());
  return r;
}

// Largest |estimate − truth| / σ over the free degrees of freedom (attitude as a rotation vector).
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

double correlation_of(const FitResult& r, const std::string& a, const std::string& b) {
  const auto& order = r.parameter_order;
  const auto ia = std::find(order.begin(), order.end(), a) - order.begin();
  const auto ib = std::find(order.begin(), order.end(), b) - order.begin();
  return r.correlation(ia, ib);
}

TEST(ConstantTorque, RecoveredWithTheOtherParametersWithin3Sigma) {
  const FitResult& r = torque_fit();
  ASSERT_TRUE(r.converged) << r.termination;
  EXPECT_EQ(r.parameters.torque_axis, 2);
  EXPECT_TRUE(r.free[kEpsilon]);
  EXPECT_EQ(r.num_free, 15);
  EXPECT_LT(std::abs(r.value[kEpsilon] - kTrueEpsilon), 3.0 * r.sigma[kEpsilon]);
  EXPECT_LT(r.sigma[kEpsilon], 0.05 * kTrueEpsilon);  // detected at > 20 σ
  EXPECT_LT(worst_z(r, spinner().truth), 3.0);
  EXPECT_NEAR(r.sigma_nT, spinner().sigma_nT, 0.05 * spinner().sigma_nT);
  for (int i = 0; i < 3; ++i) EXPECT_LT(std::abs(r.bias_nT[i] - spinner().bias_nT[i]), 3.0 * r.bias_sigma_nT[i]);
  // With the nutation (ω1, ω3 ≠ 0) ω2(t1) is entangled with λ, μ (the nutation frequency is
  // ω2 times a function of them): ε correlates little with ω2 alone, but nearly as much as on a
  // pure spin (next test) with the other parameters together: its multiple correlation
  // R² = 1 − 1 / (C_εε (C⁻¹)_εε) is 0.97, i.e. σ_ε is 1/√(1 − R²) = 6 times what it would be with
  // the rest known.
  const auto e = std::find(r.parameter_order.begin(), r.parameter_order.end(), "epsilon") - r.parameter_order.begin();
  const double r2 = 1.0 - 1.0 / (r.covariance(e, e) * r.covariance.inverse()(e, e));
  EXPECT_GT(r2, 0.9);
  EXPECT_LT(std::abs(correlation_of(r, "epsilon", "omega2")), 0.3);
  std::cout << "[ info ] epsilon " << r.value[kEpsilon] << " +- " << r.sigma[kEpsilon] << " rad/s^2 (truth "
            << kTrueEpsilon << "), sigma " << r.sigma_nT << " nT, " << r.iterations << " iterations, worst |z| "
            << worst_z(r, spinner().truth) << ", corr(epsilon, omega2) " << correlation_of(r, "epsilon", "omega2")
            << ", corr(epsilon, theta1) " << correlation_of(r, "epsilon", "theta1") << ", multiple R^2 " << r2 << "\n";
}

// A pure spin (no nutation; λ, μ, p and the device angles held: it determines neither the inertia
// nor the rotation about the spin axis apart from A's): ε is then nearly a
// change of the spin rate, with the correlation of a quadratic phase term with the linear one when
// the phase at t1 is free, −√15/4 = −0.968 for uniform sampling.
TEST(ConstantTorque, OnAPureSpinItIsNearlyARateChange) {
  test::ExampleSpec spec;
  spec.span_min = 30.0;
  spec.step_min_s = spec.step_max_s = 1.0;
  spec.sigma_nT = 300.0;
  spec.omega_rad_s = Eigen::Vector3d(0.0, 56.0, 0.0) * kDeg;
  spec.lambda = 5.598;
  spec.mu = 0.8227;
  spec.p_seed.setZero();
  spec.torque_axis = 2;
  spec.epsilon_rad_s2 = kTrueEpsilon;
  const test::ExampleSession s = test::make_example_session(spec);
  FitOptions options = with_torque();
  options.fixed = FixedParameters::parse("inertia,p,device");
  const FitResult r = fit(*s.model, s.h_nT, s.truth, options);
  ASSERT_TRUE(r.converged) << r.termination;
  const double rho = correlation_of(r, "epsilon", "omega2");
  EXPECT_NEAR(rho, -std::sqrt(15.0) / 4.0, 0.02);
  EXPECT_LT(std::abs(r.value[kEpsilon] - kTrueEpsilon), 3.0 * r.sigma[kEpsilon]);
  std::cout << "[ info ] pure spin: corr(epsilon, omega2) " << rho << " (phase model -0.968), epsilon "
            << r.value[kEpsilon] << " +- " << r.sigma[kEpsilon] << " rad/s^2, " << r.iterations << " iterations\n";
}

// Without the torque the same data cannot be fitted to the noise: the phase lag is real signal.
TEST(ConstantTorque, WithoutItTheResidualsExceedTheNoise) {
  const FitResult r = fit(*spinner().model, spinner().h_nT, start_without_epsilon());
  EXPECT_FALSE(r.free[kEpsilon]);
  EXPECT_EQ(r.value[kEpsilon], 0.0);
  EXPECT_EQ(r.num_free, 14);
  ASSERT_TRUE(r.converged) << r.termination;
  EXPECT_GT(r.sigma_nT, 1.3 * torque_fit().sigma_nT);  // the noise's σ is known to ±1 % here
  std::cout << "[ info ] without the torque: sigma " << r.sigma_nT << " nT (with it " << torque_fit().sigma_nT
            << " nT, noise " << spinner().sigma_nT << " nT)\n";
}

// Parameter `index` (named `name`) held at the estimate ± 2σ of `best` with everything else
// refitted from `best`: Φ rises by (2σ/w)² σ_res², w the profile's 1σ half-width, which must be
// the formal σ within 10 %.
void expect_profile_width_is_sigma(const test::ExampleSession& session, const FitResult& best, const FitOptions& base,
                                   int index, const std::string& name) {
  const auto i = static_cast<std::size_t>(index);
  const double value = best.value[i], sd = best.sigma[i];
  const double sigma2 = best.sigma_nT * best.sigma_nT;
  for (double k : {-2.0, 2.0}) {
    FitOptions options = base;
    options.fixed.by_name[name] = value + k * sd;
    const FitResult r = fit(*session.model, session.h_nT, InitialGuess{best.initial_state, best.parameters}, options);
    ASSERT_TRUE(r.converged) << r.termination;
    EXPECT_EQ(r.value[i], value + k * sd);
    EXPECT_FALSE(r.free[i]);
    const double rise = (r.phi_nT2 - best.phi_nT2) / sigma2;
    const double width_over_sigma = std::abs(k) / std::sqrt(rise);
    EXPECT_NEAR(width_over_sigma, 1.0, 0.1) << name << " = estimate " << k << " sigma";
    std::cout << "[ info ] " << name << " held at estimate " << k << " sigma: Phi rises by " << rise
              << " sigma^2, profile half-width / formal sigma " << width_over_sigma << "\n";
  }
}

TEST(ConstantTorque, ProfileOfEpsilonHasTheWidthOfItsFormalSigma) {
  expect_profile_width_is_sigma(spinner(), torque_fit(), with_torque(), kEpsilon, "epsilon");
}

// Off by default: ε is neither fitted nor reported, and a report with the torque carries its axis
// back through --initial.
TEST(ConstantTorque, AbsentWithoutTheOptionAndReadBackWithIt) {
  const FitResult plain = fit(*spinner().model, spinner().h_nT, start_without_epsilon(), [] {
    FitOptions o;
    o.max_iterations = 0;
    return o;
  }());
  const nlohmann::json j = report_to_json(plain);
  EXPECT_FALSE(j.at("parameters").contains("epsilon"));
  for (const auto& name : j.at("parameter_order")) EXPECT_NE(name.get<std::string>(), "epsilon");
  for (const auto& name : j.at("fixed")) EXPECT_NE(name.get<std::string>(), "epsilon");
  EXPECT_EQ(j.at("covariance").size(), 14u);

  const FitResult& r = torque_fit();
  const nlohmann::json t = report_to_json(r);
  const auto& e = t.at("parameters").at("epsilon");
  EXPECT_EQ(e.at("axis").get<int>(), 2);
  EXPECT_EQ(e.at("unit").get<std::string>(), "rad/s^2");
  EXPECT_EQ(e.at("value").get<double>(), r.value[kEpsilon]);
  EXPECT_EQ(e.at("sigma").get<double>(), r.sigma[kEpsilon]);
  EXPECT_NEAR(e.at("value_deg_s2").get<double>(), r.value[kEpsilon] * 180.0 / std::numbers::pi, 1e-20);
  const auto order = t.at("parameter_order").get<std::vector<std::string>>();
  EXPECT_NE(std::find(order.begin(), order.end(), "epsilon"), order.end());
  // No ramp unless asked for: neither among the parameters nor listed as held.
  EXPECT_FALSE(t.at("parameters").contains("epsilon_rate"));
  for (const auto& name : t.at("fixed")) EXPECT_NE(name.get<std::string>(), "epsilon_rate");
  EXPECT_FALSE(r.free[kEpsilonRate]);
  EXPECT_EQ(r.value[kEpsilonRate], 0.0);
  const InitialValues back = parse_initial_json(t.dump(1));
  EXPECT_EQ(back.guess.parameters.torque_axis, 2);
  EXPECT_EQ(back.guess.parameters.epsilon_rad_s2, r.value[kEpsilon]);
  // A value without an axis is refused, and ε held at a value needs an axis.
  EXPECT_THROW(parse_initial_json(R"({"parameters": {"epsilon": 1e-7}})"), InputError);
  FitOptions bad;
  bad.fixed.by_name["epsilon"] = 1e-7;
  EXPECT_THROW(fit(*spinner().model, spinner().h_nT, start_without_epsilon(), bad), InputError);
}

// A torque that changes over the session (the real SUCHAI-3's spin-axis torque goes from −9.6e-7
// to +4.8e-7 rad/s² within an hour): ε = 2.15e-7 rad/s² at t1 and ε̇ = −2.4e-10 rad/s³, through
// zero at 15 min and −2.2e-7 at the end; the ramp alone turns the body by ε̇ t³/6 = −13° in the
// 30 minutes.
constexpr double kTrueEpsilonRate = -2.4e-10;  // rad/s³

const test::ExampleSession& ramped_spinner() {
  static const test::ExampleSession session = [] {
    test::ExampleSpec spec;
    spec.span_min = 30.0;
    spec.step_min_s = spec.step_max_s = 1.0;
    spec.sigma_nT = 300.0;
    spec.omega_rad_s = Eigen::Vector3d(0.8, 56.0, -0.6) * kDeg;
    spec.lambda = 5.598;
    spec.mu = 0.8227;
    spec.gamma = 0.02;
    spec.alpha = -0.03;
    spec.beta = 0.01;
    spec.p_seed = Eigen::Vector3d(1e-5, -5e-6, 8e-6);
    spec.torque_axis = 2;
    spec.epsilon_rad_s2 = kTrueEpsilon;
    spec.epsilon_rate_rad_s3 = kTrueEpsilonRate;
    return test::make_example_session(spec);
  }();
  return session;
}

// The truth with neither torque term (both start at 0).
InitialGuess ramp_start() {
  InitialGuess g = ramped_spinner().truth;
  g.parameters.epsilon_rad_s2 = g.parameters.epsilon_rate_rad_s3 = 0.0;
  g.parameters.torque_axis = 0;
  return g;
}

FitOptions with_ramp() {
  FitOptions o = with_torque();
  o.torque_rate = true;
  return o;
}

const FitResult& ramp_fit() {
  static const FitResult r = fit(*ramped_spinner().model, ramped_spinner().h_nT, ramp_start(), with_ramp());
  return r;
}

TEST(TorqueRamp, RecoveredWithTheOtherParametersWithin3Sigma) {
  const FitResult& r = ramp_fit();
  ASSERT_TRUE(r.converged) << r.termination;
  EXPECT_TRUE(r.free[kEpsilon]);
  EXPECT_TRUE(r.free[kEpsilonRate]);
  EXPECT_EQ(r.num_free, 16);
  EXPECT_LT(std::abs(r.value[kEpsilon] - kTrueEpsilon), 3.0 * r.sigma[kEpsilon]);
  EXPECT_LT(std::abs(r.value[kEpsilonRate] - kTrueEpsilonRate), 3.0 * r.sigma[kEpsilonRate]);
  EXPECT_LT(r.sigma[kEpsilonRate], 0.1 * std::abs(kTrueEpsilonRate));  // detected at > 10 σ
  EXPECT_LT(worst_z(r, ramped_spinner().truth), 3.0);
  EXPECT_NEAR(r.sigma_nT, ramped_spinner().sigma_nT, 0.05 * ramped_spinner().sigma_nT);
  std::cout << "[ info ] ramp: epsilon " << r.value[kEpsilon] << " +- " << r.sigma[kEpsilon] << " rad/s^2 (truth "
            << kTrueEpsilon << "), epsilon_rate " << r.value[kEpsilonRate] << " +- " << r.sigma[kEpsilonRate]
            << " rad/s^3 (truth " << kTrueEpsilonRate << "), corr " << correlation_of(r, "epsilon", "epsilon_rate")
            << ", sigma " << r.sigma_nT << " nT, " << r.iterations << " iterations, worst |z| "
            << worst_z(r, ramped_spinner().truth) << "\n";
}

// A constant torque alone cannot follow the ramp's cubic phase over 30 min, though the free ω(t1),
// ε and the attitude absorb all but a small part of it (σ 305 against 302 nT): the rise of Φ
// without the rate, in units of σ², is the likelihood-ratio statistic of ε̇ = 0 and must match
// the Wald statistic (ε̇ / σ_ε̇)² of the fit with it (equal for a linear model; ~10 % apart here),
// far beyond chance. ε then comes out near the torque's mean over the session, not its value at t1.
TEST(TorqueRamp, AConstantTorqueAloneMissesItByTheRatesOwnSignificance) {
  const FitResult& ramp = ramp_fit();
  const FitResult r = fit(*ramped_spinner().model, ramped_spinner().h_nT, ramp_start(), with_torque());
  ASSERT_TRUE(r.converged) << r.termination;
  EXPECT_FALSE(r.free[kEpsilonRate]);
  const double likelihood_ratio = (r.phi_nT2 - ramp.phi_nT2) / (ramp.sigma_nT * ramp.sigma_nT);
  const double wald = std::pow(ramp.value[kEpsilonRate] / ramp.sigma[kEpsilonRate], 2);
  EXPECT_GT(likelihood_ratio, 25.0);  // > 5 σ
  EXPECT_NEAR(likelihood_ratio / wald, 1.0, 0.2);
  EXPECT_LT(std::abs(r.value[kEpsilon] - (kTrueEpsilon + kTrueEpsilonRate * 900.0)), 0.2 * kTrueEpsilon);
  std::cout << "[ info ] constant torque on the ramp: sigma " << r.sigma_nT << " nT (with the ramp " << ramp.sigma_nT
            << " nT), likelihood ratio " << likelihood_ratio << " against Wald " << wald << ", epsilon "
            << r.value[kEpsilon] << " rad/s^2 (mean of the truth " << kTrueEpsilon + kTrueEpsilonRate * 900.0 << ")\n";
}

// The profile of Φ in ε̇, as for ε above: held at the estimate ± 2σ, the rest refitted.
TEST(TorqueRamp, ProfileOfTheRateHasTheWidthOfItsFormalSigma) {
  expect_profile_width_is_sigma(ramped_spinner(), ramp_fit(), with_ramp(), kEpsilonRate, "epsilon_rate");
}

// report.json carries the rate with its unit and axis, and --initial reads it back (the rate then
// stays free in a refit without the option: the initial values have one); a rate needs an axis.
TEST(TorqueRamp, ReportedAndReadBackAndRefusedWithoutAnAxis) {
  const FitResult& r = ramp_fit();
  const nlohmann::json t = report_to_json(r);
  const auto& e = t.at("parameters").at("epsilon_rate");
  EXPECT_EQ(e.at("axis").get<int>(), 2);
  EXPECT_EQ(e.at("unit").get<std::string>(), "rad/s^3");
  EXPECT_EQ(e.at("value").get<double>(), r.value[kEpsilonRate]);
  EXPECT_EQ(e.at("sigma").get<double>(), r.sigma[kEpsilonRate]);
  EXPECT_NEAR(e.at("value_deg_s3").get<double>(), r.value[kEpsilonRate] * 180.0 / std::numbers::pi, 1e-22);
  const auto order = t.at("parameter_order").get<std::vector<std::string>>();
  EXPECT_NE(std::find(order.begin(), order.end(), "epsilon_rate"), order.end());
  EXPECT_EQ(t.at("covariance").size(), 16u);
  const InitialValues back = parse_initial_json(t.dump(1));
  EXPECT_EQ(back.guess.parameters.torque_axis, 2);
  EXPECT_EQ(back.guess.parameters.epsilon_rate_rad_s3, r.value[kEpsilonRate]);
  EXPECT_TRUE(fit_torque_rate(false, 2, back.guess.parameters));
  EXPECT_THROW(parse_initial_json(R"({"parameters": {"epsilon_rate": 1e-10}})"), InputError);
  FitOptions no_axis;
  no_axis.torque_rate = true;
  EXPECT_THROW(fit(*ramped_spinner().model, ramped_spinner().h_nT, ramp_start(), no_axis), InputError);
  FitOptions held_without_axis;
  held_without_axis.fixed.by_name["epsilon_rate"] = 1e-10;
  EXPECT_THROW(fit(*ramped_spinner().model, ramped_spinner().h_nT, ramp_start(), held_without_axis), InputError);
}

}  // namespace
}  // namespace magrec
