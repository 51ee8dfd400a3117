// Torque-free motion (p = 0, gravity gradient switched off) through MeasurementModel::propagate
// with tight integrator options (rtol 1e-13; at the default 2e-12 the energy stays within 2e-11 but
// the TEME momentum and |Q| drift reach 6e-10 / 4e-10 at 88 deg/s, printed for information): conservation of kinetic
// energy and of the angular momentum in TEME, |Q| drift, the axisymmetric regular precession and the triaxial
// Euler–Poinsot solution (Jacobi elliptic functions from Boost.Math), all over 12 hours; and a constant torque about
// the axis of a pure spin against its closed form (uniform angular acceleration).
#include <cmath>
#include <iostream>
#include <memory>
#include <numbers>

#include <gtest/gtest.h>
#include <boost/math/special_functions/jacobi_elliptic.hpp>

#include "analytic_environment.hpp"
#include "common/angles.hpp"
#include "magrec/dynamics/measurement_model.hpp"
#include "magrec/frames/rotations.hpp"

namespace magrec {
namespace {

using magrec::test::kDeg;
constexpr double kTwelveHours_s = 43200.0;

std::shared_ptr<const Environment> any_environment() {
  return std::make_shared<test::ConstantEnvironment>(Eigen::Vector3d(7000, 0, 0), Eigen::Vector3d(0, 0, 30000));
}

IntegratorOptions tight() {
  IntegratorOptions o;
  o.relative_tolerance = 1e-13;
  o.absolute_tolerance = 1e-15;
  return o;
}

ModelParameters torque_free(double lambda, double mu) {
  ModelParameters p;
  p.lambda = lambda;
  p.mu = mu;
  p.gravity_gradient_torque = false;
  return p;
}

Eigen::Vector3d inertia_of(double lambda, double mu) { return {lambda, 1 + lambda * mu, 1.0}; }  // I3 = 1

struct ConservationCase {
  double lambda, mu;
  Eigen::Vector3d omega_deg_s;
};

TEST(TorqueFree, EnergyMomentumAndNormConservedOver12Hours) {
  const ConservationCase cases[] = {
      {1.226, 0.306, {2.0, -3.0, 1.5}}, {0.6, -0.3, {10.0, 4.0, -20.0}}, {1.5, 0.1, {60.0, -40.0, 50.0}}};
  for (const auto& c : cases) {
    const MeasurementModel model(any_environment(), test::uniform_times(kTwelveHours_s, 60.0), tight());
    RotationalState s0;
    s0.omega_body_rad_s = c.omega_deg_s * kDeg;
    s0.q_body_to_teme = Eigen::Vector4d(0.3, -0.5, 0.7, 0.2).normalized();
    const auto states = model.propagate(s0, torque_free(c.lambda, c.mu));
    const Eigen::Vector3d inertia = inertia_of(c.lambda, c.mu);
    auto energy = [&](const RotationalState& s) {
      return 0.5 * s.omega_body_rad_s.dot(inertia.cwiseProduct(s.omega_body_rad_s));
    };
    auto momentum = [&](const RotationalState& s) {
      return Eigen::Vector3d(quaternion_to_matrix(s.q_body_to_teme) * inertia.cwiseProduct(s.omega_body_rad_s));
    };
    const double e0 = energy(s0);
    const Eigen::Vector3d l0 = momentum(s0);
    double max_e = 0, max_l = 0, max_q = 0;
    for (const auto& s : states) {
      max_e = std::max(max_e, std::abs(energy(s) - e0) / e0);
      max_l = std::max(max_l, (momentum(s) - l0).cwiseAbs().maxCoeff() / l0.norm());
      max_q = std::max(max_q, std::abs(s.q_body_to_teme.norm() - 1));
    }
    std::cout << "[ info ] |omega| " << c.omega_deg_s.norm() << " deg/s: rel. energy error " << max_e
              << ", rel. momentum error " << max_l << ", |Q|-1 " << max_q << "\n";
    EXPECT_LT(max_e, 1e-10);
    EXPECT_LT(max_l, 1e-10);
    EXPECT_LT(max_q, 1e-10);
    // For information: the same at the default options (not asserted; see the header comment).
    const auto states_default = MeasurementModel(any_environment(), test::uniform_times(kTwelveHours_s, 60.0))
                                    .propagate(s0, torque_free(c.lambda, c.mu));
    double def_e = 0, def_l = 0, def_q = 0;
    for (const auto& s : states_default) {
      def_e = std::max(def_e, std::abs(energy(s) - e0) / e0);
      def_l = std::max(def_l, (momentum(s) - l0).cwiseAbs().maxCoeff() / l0.norm());
      def_q = std::max(def_q, std::abs(s.q_body_to_teme.norm() - 1));
    }
    std::cout << "[ info ]   at default options: energy " << def_e << ", momentum " << def_l << ", |Q|-1 " << def_q
              << "\n";
  }
}

// I1 ≠ I2 = I3 (μ = 0): ω1 constant, ω⊥ turning at −(1−λ)ω1, and the attitude
// Q(t) = q(L̂, |L|/I3 · t) ∘ Q0 ∘ q(e1, (1−λ)ω1 t).
TEST(TorqueFree, AxisymmetricRegularPrecession) {
  const double lambda = 1.5;
  const Eigen::Vector3d w0 = Eigen::Vector3d(4.0, -2.0, 3.0) * kDeg;
  const Quaternion4 q0 = Eigen::Vector4d(0.8, 0.1, -0.4, 0.3).normalized();
  const std::vector<double> times = test::uniform_times(kTwelveHours_s, 30.0);
  const MeasurementModel model(any_environment(), times, tight());
  const auto states = model.propagate({w0, q0}, torque_free(lambda, 0.0));
  const Eigen::Vector3d inertia = inertia_of(lambda, 0.0);
  const Eigen::Vector3d l_teme = quaternion_to_matrix(q0) * inertia.cwiseProduct(w0);
  const double rate_precession = l_teme.norm() / inertia[2];
  const double rate_body = (1 - lambda) * w0[0];
  double max_w = 0, max_q = 0;
  for (std::size_t n = 0; n < times.size(); ++n) {
    const double t = times[n];
    const double phi = -rate_body * t;  // ω⊥ turns by −(1−λ)ω1 t about e1
    const Eigen::Vector3d w_ref(w0[0], std::cos(phi) * w0[1] - std::sin(phi) * w0[2],
                                std::sin(phi) * w0[1] + std::cos(phi) * w0[2]);
    const Quaternion4 q_ref = quaternion_multiply(
        quaternion_multiply(quaternion_from_rotation_vector(l_teme.normalized() * rate_precession * t), q0),
        quaternion_from_rotation_vector(Eigen::Vector3d::UnitX() * rate_body * t));
    max_w = std::max(max_w, (states[n].omega_body_rad_s - w_ref).cwiseAbs().maxCoeff() / w0.norm());
    max_q = std::max(max_q, (states[n].q_body_to_teme - q_ref).cwiseAbs().maxCoeff());
  }
  std::cout << "[ info ] regular precession: rel. omega error " << max_w << ", quaternion error " << max_q << "\n";
  EXPECT_LT(max_w, 1e-9);
  EXPECT_LT(max_q, 1e-9);
}

// Landau & Lifshitz §37 for I_A < I_B < I_C (a cyclic relabelling of the body axes) and
// M² > 2E I_B, with Ω_B(0) = 0, Ω_A(0), Ω_C(0) > 0:
//   Ω_A = Ω_A0 cn τ,  Ω_B = w_B sn τ,  Ω_C = Ω_C0 dn τ,  τ = s t.
struct EulerPoinsot {
  double wa, wb, wc, s, k;
  EulerPoinsot(double ia, double ib, double ic, double wa0, double wc0) : wa(wa0), wc(wc0) {
    const double e2 = ia * wa0 * wa0 + ic * wc0 * wc0;
    const double m2 = ia * ia * wa0 * wa0 + ic * ic * wc0 * wc0;
    wb = std::sqrt((e2 * ic - m2) / (ib * (ic - ib)));
    s = std::sqrt((ic - ib) * (m2 - e2 * ia) / (ia * ib * ic));
    k = std::sqrt((ib - ia) * (e2 * ic - m2) / ((ic - ib) * (m2 - e2 * ia)));
  }
  Eigen::Vector3d at(double t) const {  // (Ω_A, Ω_B, Ω_C)
    double cn, dn;
    const double sn = boost::math::jacobi_elliptic(k, s * t, &cn, &dn);
    return {wa * cn, wb * sn, wc * dn};
  }
};

TEST(TorqueFree, TriaxialEulerPoinsotSolution) {
  struct Case {
    double lambda, mu;
    int axis_a, axis_b, axis_c;  // body axes (0-based) playing A, B, C (cyclic order)
    double wa0_deg_s, wc0_deg_s;
  };
  // Seed-like inertia: I3 < I1 < I2 (A, B, C = 3, 1, 2); and I1 < I2 < I3 (A, B, C = 1, 2, 3).
  const Case cases[] = {{1.226, 0.306, 2, 0, 1, 1.5, 3.0}, {0.6, -0.3, 0, 1, 2, 8.0, 20.0}};
  for (const auto& c : cases) {
    const Eigen::Vector3d inertia = inertia_of(c.lambda, c.mu);
    const EulerPoinsot ref(inertia[c.axis_a], inertia[c.axis_b], inertia[c.axis_c], c.wa0_deg_s * kDeg,
                           c.wc0_deg_s * kDeg);
    ASSERT_GT(ref.k, 0.05);
    ASSERT_LT(ref.k, 0.99);
    Eigen::Vector3d w0 = Eigen::Vector3d::Zero();
    w0[c.axis_a] = c.wa0_deg_s * kDeg;
    w0[c.axis_c] = c.wc0_deg_s * kDeg;
    const std::vector<double> times = test::uniform_times(kTwelveHours_s, 20.0);
    const MeasurementModel model(any_environment(), times, tight());
    const auto states = model.propagate({w0, Eigen::Vector4d(0.5, 0.5, -0.5, 0.5)}, torque_free(c.lambda, c.mu));
    double max_rel = 0;
    for (std::size_t n = 0; n < times.size(); ++n) {
      const Eigen::Vector3d abc = ref.at(times[n]);
      Eigen::Vector3d w_ref;
      w_ref[c.axis_a] = abc[0];
      w_ref[c.axis_b] = abc[1];
      w_ref[c.axis_c] = abc[2];
      max_rel = std::max(max_rel, (states[n].omega_body_rad_s - w_ref).cwiseAbs().maxCoeff() / w_ref.norm());
    }
    std::cout << "[ info ] Euler-Poinsot lambda " << c.lambda << " mu " << c.mu << " k " << ref.k
              << ": max rel. omega error " << max_rel << "\n";
    EXPECT_LT(max_rel, 1e-9);
  }
}

// A constant torque about the spin axis of a pure spin (ω1 = ω3 = 0, so every gyroscopic term
// vanishes): ω2(t) = ω0 + ε t and Q(t) = Q0 ∘ exp(φ e2) with φ = ω0 t + ε t²/2, exactly. SUCHAI-3's
// CAD ratios (λ 5.6, μ 0.82: x2 the major axis), 56 deg/s, ε = 1e-5 rad/s² (a 10 % rate change and
// 16 turns of phase in 30 minutes).
TEST(ConstantTorque, SpinAxisTorqueIsAUniformAngularAcceleration) {
  const double omega0 = 56.0 * kDeg, epsilon = 1e-5, span_s = 1800.0;
  const MeasurementModel model(any_environment(), test::uniform_times(span_s, 60.0), tight());
  RotationalState s0;
  s0.omega_body_rad_s = Eigen::Vector3d(0.0, omega0, 0.0);
  s0.q_body_to_teme = Eigen::Vector4d(0.3, -0.5, 0.7, 0.2).normalized();
  ModelParameters p = torque_free(5.6, 0.82);
  p.torque_axis = 2;
  p.epsilon_rad_s2 = epsilon;
  const auto states = model.propagate(s0, p);
  const std::vector<double> times = test::uniform_times(span_s, 60.0);
  double worst_rate = 0, worst_angle = 0;
  for (std::size_t n = 0; n < states.size(); ++n) {
    const double t = times[n];
    const double phi = omega0 * t + 0.5 * epsilon * t * t;
    const Quaternion4 expected =
        quaternion_multiply(s0.q_body_to_teme, quaternion_from_rotation_vector(phi * Eigen::Vector3d::UnitY()));
    const Eigen::Vector3d w = states[n].omega_body_rad_s;
    EXPECT_NEAR(w[0], 0.0, 1e-15);
    EXPECT_NEAR(w[1], omega0 + epsilon * t, 1e-12 * omega0) << "t = " << t;
    EXPECT_NEAR(w[2], 0.0, 1e-15);
    // Angle between the two attitudes: 2 asin |vector part of expected⁻¹ ∘ got|.
    const Quaternion4 conj(expected[0], -expected[1], -expected[2], -expected[3]);
    const double angle =
        2.0 * std::asin(std::min(1.0, quaternion_multiply(conj, states[n].q_body_to_teme).tail<3>().norm()));
    EXPECT_LT(angle, 1e-9) << "t = " << t;
    worst_rate = std::max(worst_rate, std::abs(w[1] - omega0 - epsilon * t));
    worst_angle = std::max(worst_angle, angle);
  }
  std::cout << "[ info ] spin-axis torque over 30 min: worst rate error " << worst_rate << " rad/s, attitude error "
            << worst_angle << " rad (phase " << (0.5 * epsilon * span_s * span_s) << " rad from epsilon)\n";
}

}  // namespace
}  // namespace magrec
