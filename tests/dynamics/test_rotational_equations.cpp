// Tests of the seed's equations of motion (seed units): against the independent reference vectors,
// against Euler's equations with the torques evaluated directly in SI, and the hand-derived
// Jacobians against central finite differences.
#include <algorithm>
#include <cmath>
#include <fstream>
#include <iostream>
#include <random>
#include <stdexcept>

#include <gtest/gtest.h>
#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "common/random_vector.hpp"
#include "magrec/dynamics/rotational_equations.hpp"
#include "magrec/dynamics/seed_units.hpp"
#include "magrec/frames/rotations.hpp"

namespace magrec {
namespace {

Eigen::Vector3d vec3(const nlohmann::json& j) { return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()}; }

TEST(RotationalEquations, MatchesSeedReferenceVectors) {
  std::ifstream in(MAGREC_TEST_DATA_DIR "/dynamics/seed_model_vectors.json");
  ASSERT_TRUE(in) << "missing seed_model_vectors.json";
  const nlohmann::json j = nlohmann::json::parse(in);
  ASSERT_GE(j.at("rhs").size(), 5u);
  double worst = 0;
  for (const auto& c : j.at("rhs")) {
    RotationalVector y;
    y.head<3>() = vec3(c.at("omega"));
    for (int i = 0; i < 4; ++i) y[3 + i] = c.at("quaternion")[i].get<double>();
    const RotationalEquations eq(c.at("lambda").get<double>(), c.at("mu").get<double>(), vec3(c.at("p")));
    const RotationalVector f = eq.rhs(y, vec3(c.at("x_teme")), vec3(c.at("h_teme_nT")));
    const Eigen::Vector3d dw_ref = vec3(c.at("domega_dt"));
    Eigen::Vector4d dq_ref;
    for (int i = 0; i < 4; ++i) dq_ref[i] = c.at("dquaternion_dt")[i].get<double>();
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(f[i], dw_ref[i], 1e-12 * dw_ref.norm()) << "domega component " << i;
    for (int i = 0; i < 4; ++i) EXPECT_NEAR(f[3 + i], dq_ref[i], 1e-12 * dq_ref.norm()) << "dQ component " << i;
    worst = std::max({worst, (f.head<3>() - dw_ref).cwiseAbs().maxCoeff() / dw_ref.norm(),
                      (f.tail<4>() - dq_ref).cwiseAbs().maxCoeff() / dq_ref.norm()});
  }
  std::cout << "[ info ] seed reference right-hand sides: worst relative difference " << worst << "\n";
}

struct RandomCase {
  RotationalVector y;
  Eigen::Vector3d x_teme_Mm, h_teme_nT, p_seed;
  double lambda, mu, i3;
};

RandomCase random_case(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1.0, 1.0), pos(0.5, 1.5);
  RandomCase c;
  // Physical principal moments (triangle inequalities), then λ, μ from them.
  double i1, i2, i3;
  do {
    i1 = 2.0 * pos(rng), i2 = 2.0 * pos(rng), i3 = 2.0 * pos(rng);
  } while (i1 + i2 <= i3 || i2 + i3 <= i1 || i1 + i3 <= i2);
  c.lambda = i1 / i3;
  c.mu = (i2 - i3) / i1;
  c.i3 = i3;
  const double rate_rad_s = std::pow(10.0, -4.0 + 3.0 * (u(rng) + 1) / 2);  // 1e-4 .. 1e-1 rad/s
  const Eigen::Vector3d w_dir = magrec::test::random_vector<3>(u, rng).normalized();
  c.y.head<3>() = w_dir * rate_rad_s / seed_units::kRate_rad_s;
  c.y.tail<4>() = magrec::test::random_vector<4>(u, rng).normalized();
  c.x_teme_Mm = magrec::test::random_vector<3>(u, rng).normalized();
  c.x_teme_Mm *= 6.7 + 0.5 * pos(rng);
  c.h_teme_nT = magrec::test::random_vector<3>(u, rng) * 40000.0;
  c.p_seed = magrec::test::random_vector<3>(u, rng) * 2e-4;
  return c;
}

// I ω' = −ω × Iω + 3μ/r⁵ r × (I r) + m × B (+ M e_k), all in SI, I reconstructed from λ, μ; the
// constant torque M e_k enters as ε = M / I_k.
TEST(RotationalEquations, EulerEquationsWithDirectTorquesInSI) {
  std::mt19937 rng(12345);
  double worst = 0;
  constexpr double kMuSI = 3.986004418e14;  // m³/s²
  for (int trial = 0; trial < 200; ++trial) {
    const RandomCase c = random_case(rng);
    const Eigen::Vector3d inertia(c.lambda * c.i3, c.i3 * (1 + c.lambda * c.mu), c.i3);  // kg m²
    const Eigen::Matrix3d cq = quaternion_to_matrix(c.y.tail<4>());
    const Eigen::Vector3d r_m = cq.transpose() * c.x_teme_Mm * 1e6;
    const Eigen::Vector3d b_T = cq.transpose() * c.h_teme_nT * 1e-9;
    const Eigen::Vector3d w = c.y.head<3>() * seed_units::kRate_rad_s;
    const Eigen::Vector3d m_Am2 = c.p_seed * seed_units::kDipoleSI * inertia[0];
    const double r = r_m.norm();
    const Eigen::Vector3d tau_gg = 3 * kMuSI / std::pow(r, 5) * r_m.cross(inertia.cwiseProduct(r_m));
    const Eigen::Vector3d tau_mag = m_Am2.cross(b_T);
    const Eigen::Vector3d gyro = -w.cross(inertia.cwiseProduct(w));

    // A body torque of the size of the others, about a random axis.
    const int axis = 1 + trial % 3;
    const double torque_Nm = (trial % 2 == 0 ? 1.0 : -1.0) * (tau_gg.norm() + tau_mag.norm() + 1e-12);
    const double epsilon_rad_s2 = torque_Nm / inertia[axis - 1];
    for (int variant = 0; variant < 4; ++variant) {  // gravity only, dipole only, both, both + torque
      const bool gravity = variant != 1;
      const Eigen::Vector3d p = variant == 0 ? Eigen::Vector3d::Zero() : c.p_seed;
      const RotationalEquations eq(c.lambda, c.mu, p, gravity, variant == 3 ? axis : 0,
                                   epsilon_rad_s2 / seed_units::kAcceleration_rad_s2);
      const Eigen::Vector3d dw_si = eq.rhs(c.y, c.x_teme_Mm, c.h_teme_nT).head<3>() * 1e-6;  // rad/s²
      const Eigen::Vector3d lhs = inertia.cwiseProduct(dw_si);
      const Eigen::Vector3d rhs =
          gyro + (gravity ? tau_gg : Eigen::Vector3d::Zero()) + (variant == 0 ? Eigen::Vector3d::Zero() : tau_mag) +
          (variant == 3 ? Eigen::Vector3d(torque_Nm * Eigen::Vector3d::Unit(axis - 1)) : Eigen::Vector3d::Zero());
      const double scale = gyro.norm() + tau_gg.norm() + tau_mag.norm() + std::abs(torque_Nm);
      for (int i = 0; i < 3; ++i)
        EXPECT_NEAR(lhs[i], rhs[i], 1e-12 * scale) << "trial " << trial << " variant " << variant;
      worst = std::max(worst, (lhs - rhs).cwiseAbs().maxCoeff() / scale);
    }
  }
  std::cout << "[ info ] Euler equations with SI torques: worst relative difference " << worst << "\n";
}

TEST(RotationalEquations, BodyFromTemeIsTransposeOfQuaternionMatrix) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int trial = 0; trial < 50; ++trial) {
    const Quaternion4 q = magrec::test::random_vector<4>(u, rng).normalized();
    const Eigen::Vector3d v = magrec::test::random_vector<3>(u, rng);
    const Eigen::Vector3d ref = quaternion_to_matrix(q).transpose() * v;
    const Eigen::Vector3d got = body_from_teme(q, v);
    for (int i = 0; i < 3; ++i) EXPECT_NEAR(got[i], ref[i], 1e-15 * 4);
    // Jacobian with respect to the (unconstrained) quaternion components.
    const Eigen::Matrix<double, 3, 4> jac = body_from_teme_jacobian(q, v);
    for (int k = 0; k < 4; ++k) {
      const double d = 1e-6;
      Quaternion4 qp = q, qm = q;
      qp[k] += d;
      qm[k] -= d;
      const Eigen::Vector3d fd = (body_from_teme(qp, v) - body_from_teme(qm, v)) / (2 * d);
      for (int i = 0; i < 3; ++i) EXPECT_NEAR(jac(i, k), fd[i], 1e-9);
    }
  }
}

// The ω rows of the tangent Jacobian, ∂ω'/∂(ω, η), ∂ω'/∂(p, λ, μ) and ∂ω'/∂ε = e_k, against
// central differences (η: Q → Q ∘ exp(η)), for random states with and without a constant torque;
// and the assembled sensitivity right-hand side.
TEST(RotationalEquations, JacobiansMatchFiniteDifferences) {
  std::mt19937 rng(99);
  double worst = 0;
  for (int trial = 0; trial < 100; ++trial) {
    const RandomCase c = random_case(rng);
    const bool gravity = trial % 4 != 3;
    const int axis = trial % 4;                       // 0: no constant torque
    const double epsilon = 1e-3 * (1.0 + trial % 5);  // seed units (1e-6 rad/s²)
    const double rate = 2e-3 * (trial % 3);           // seed units (1e-9 rad/s³): ramps on 2 of 3
    const double tau = 0.37 * (1 + trial % 7);        // seed time (1e3 s since t1)
    const RotationalEquations eq(c.lambda, c.mu, c.p_seed, gravity, axis, epsilon, rate);
    Eigen::Matrix<double, 3, 6> j;
    Eigen::Matrix<double, 3, 5> jp;
    eq.jacobians(c.y, c.x_teme_Mm, c.h_teme_nT, j, jp);
    auto wdot = [&](const RotationalEquations& e, const RotationalVector& y) -> Eigen::Vector3d {
      return e.rhs(y, c.x_teme_Mm, c.h_teme_nT, tau).head<3>();
    };
    auto check = [&](double exact, double fd, double scale, const char* what, int i, int k) {
      const double err = std::abs(exact - fd) / std::max(scale, 1e-3);
      worst = std::max(worst, err);
      EXPECT_LE(err, 1e-7) << "trial " << trial << " " << what << " " << i << "," << k;
    };
    for (int k = 0; k < 6; ++k) {
      RotationalVector yp = c.y, ym = c.y;
      double d;
      if (k < 3) {
        d = 1e-6 * std::max(1.0, c.y.head<3>().norm());
        yp[k] += d;
        ym[k] -= d;
      } else {
        d = 1e-6;
        const Quaternion4 q = c.y.tail<4>();
        yp.tail<4>() = quaternion_multiply(q, quaternion_from_rotation_vector(d * Eigen::Vector3d::Unit(k - 3)));
        ym.tail<4>() = quaternion_multiply(q, quaternion_from_rotation_vector(-d * Eigen::Vector3d::Unit(k - 3)));
      }
      const Eigen::Vector3d fd = (wdot(eq, yp) - wdot(eq, ym)) / (2 * d);
      for (int i = 0; i < 3; ++i) check(j(i, k), fd[i], fd.norm(), "dwdot/d(w,eta)", i, k);
    }
    for (int k = 0; k < 5; ++k) {
      Eigen::Vector3d pp = c.p_seed, pm = c.p_seed;
      double lp = c.lambda, lm = c.lambda, mp = c.mu, mm = c.mu;
      const double d = k < 3 ? 1e-8 : 1e-6;
      if (k < 3) pp[k] += d, pm[k] -= d;
      if (k == 3) lp += d, lm -= d;
      if (k == 4) mp += d, mm -= d;
      const RotationalEquations ep(lp, mp, pp, gravity, axis, epsilon, rate),
          em(lm, mm, pm, gravity, axis, epsilon, rate);
      const Eigen::Vector3d fd = (wdot(ep, c.y) - wdot(em, c.y)) / (2 * d);
      for (int i = 0; i < 3; ++i) check(jp(i, k), fd[i], fd.norm(), "dwdot/dparam", i, k);
    }

    // ∂ω'/∂ε: ε enters ω_k' alone (exactly linear, so the difference is exact to rounding).
    {
      const double d = 1e-3;
      const RotationalEquations ep(c.lambda, c.mu, c.p_seed, gravity, axis, epsilon + d, rate),
          em(c.lambda, c.mu, c.p_seed, gravity, axis, epsilon - d, rate);
      const Eigen::Vector3d fd = (wdot(ep, c.y) - wdot(em, c.y)) / (2 * d);
      for (int i = 0; i < 3; ++i) EXPECT_NEAR(fd[i], axis == i + 1 ? 1.0 : 0.0, 1e-6) << "trial " << trial;
    }
    // ∂ω'/∂ε̇ = t e_k, likewise exact; and the ramp is ε + ε̇ t on top of the constant torque's ω'.
    {
      const double d = 1e-3;
      const RotationalEquations ep(c.lambda, c.mu, c.p_seed, gravity, axis, epsilon, rate + d),
          em(c.lambda, c.mu, c.p_seed, gravity, axis, epsilon, rate - d), e0(c.lambda, c.mu, c.p_seed, gravity, 0);
      const Eigen::Vector3d fd = (wdot(ep, c.y) - wdot(em, c.y)) / (2 * d);
      const Eigen::Vector3d torque = wdot(eq, c.y) - wdot(e0, c.y);
      for (int i = 0; i < 3; ++i) {
        EXPECT_NEAR(fd[i], axis == i + 1 ? tau : 0.0, 1e-6 * tau) << "trial " << trial;
        EXPECT_NEAR(torque[i], axis == i + 1 ? epsilon + rate * tau : 0.0, 1e-9) << "trial " << trial;
      }
    }

    // The assembled system: state derivative identical to rhs(); sensitivity columns as documented
    // (p, λ, μ in columns 6..10, ε in 11, ε̇ in 12).
    TangentSensitivity s = TangentSensitivity::Random(), ds;
    RotationalVector dy;
    eq.rhs_with_sensitivities(c.y, Eigen::Map<const TangentSensitivity>(s.data()), c.x_teme_Mm, c.h_teme_nT, tau, dy,
                              Eigen::Map<TangentSensitivity>(ds.data()));
    const RotationalVector f = eq.rhs(c.y, c.x_teme_Mm, c.h_teme_nT, tau);
    for (int i = 0; i < 7; ++i) EXPECT_EQ(dy[i], f[i]);
    const Eigen::Vector3d w = c.y.head<3>();
    for (int col = 0; col < kNumDynamicParameters; ++col) {
      Eigen::Vector3d top = j * s.col(col);
      if (col >= 6 && col <= 10) top += jp.col(col - 6);
      if (col == kNumDynamicParameters - 2 && axis != 0) top[axis - 1] += 1.0;
      if (col == kNumDynamicParameters - 1 && axis != 0) top[axis - 1] += tau;
      const Eigen::Vector3d bottom = s.col(col).head<3>() - w.cross(Eigen::Vector3d(s.col(col).tail<3>()));
      for (int i = 0; i < 3; ++i) {
        EXPECT_NEAR(ds(i, col), top[i], 1e-13 * std::max(1.0, top.norm()));
        EXPECT_NEAR(ds(3 + i, col), bottom[i], 1e-13 * std::max(1.0, bottom.norm()));
      }
    }
  }
  std::cout << "[ info ] worst relative Jacobian error vs central differences: " << worst << "\n";
}

// Without a torque the 11 columns before ε, ε̇ are integrated alone (measurement_model.cpp): each
// is bit for bit the 13-column system's, and the short system refuses equations with a torque.
TEST(RotationalEquations, TorqueFreeColumnsAreTheFullSystemsBitForBit) {
  constexpr int kShort = kNumTorqueFreeDynamicParameters;
  std::mt19937 rng(11);
  for (int trial = 0; trial < 20; ++trial) {
    const RandomCase c = random_case(rng);
    const RotationalEquations eq(c.lambda, c.mu, c.p_seed);
    const TangentSensitivity s = TangentSensitivity::Random();
    TangentSensitivity ds;
    RotationalVector dy, dy_short;
    eq.rhs_with_sensitivities(c.y, Eigen::Map<const TangentSensitivity>(s.data()), c.x_teme_Mm, c.h_teme_nT, 0.7, dy,
                              Eigen::Map<TangentSensitivity>(ds.data()));
    const TangentSensitivityOf<kShort> s_short = s.leftCols<kShort>();
    TangentSensitivityOf<kShort> ds_short;
    eq.rhs_with_sensitivities<kShort>(c.y, Eigen::Map<const TangentSensitivityOf<kShort>>(s_short.data()), c.x_teme_Mm,
                                      c.h_teme_nT, 0.7, dy_short,
                                      Eigen::Map<TangentSensitivityOf<kShort>>(ds_short.data()));
    for (int i = 0; i < 7; ++i) EXPECT_EQ(dy_short[i], dy[i]) << "trial " << trial;
    for (int r = 0; r < 6; ++r)
      for (int col = 0; col < kShort; ++col) EXPECT_EQ(ds_short(r, col), ds(r, col)) << "trial " << trial;
    const RotationalEquations torqued(c.lambda, c.mu, c.p_seed, true, 2, 1e-3, 1e-4);
    EXPECT_THROW(torqued.rhs_with_sensitivities<kShort>(
                     c.y, Eigen::Map<const TangentSensitivityOf<kShort>>(s_short.data()), c.x_teme_Mm, c.h_teme_nT, 0.7,
                     dy_short, Eigen::Map<TangentSensitivityOf<kShort>>(ds_short.data())),
                 std::logic_error);
  }
}

// η kinematics: with Q̃ = Q ∘ exp(η) and ω̃ = ω + δω, d/dt of the attitude difference is δω − ω × η.
TEST(RotationalEquations, TangentKinematicsMatchFiniteDifferences) {
  std::mt19937 rng(5);
  for (int trial = 0; trial < 20; ++trial) {
    const RandomCase c = random_case(rng);
    const RotationalEquations eq(c.lambda, c.mu, c.p_seed);
    TangentSensitivity s = TangentSensitivity::Random();
    TangentSensitivity ds;
    RotationalVector dy;
    eq.rhs_with_sensitivities(c.y, Eigen::Map<const TangentSensitivity>(s.data()), c.x_teme_Mm, c.h_teme_nT, 0.0, dy,
                              Eigen::Map<TangentSensitivity>(ds.data()));
    const Eigen::Matrix<double, 4, kNumDynamicParameters> dq =
        RotationalEquations::quaternion_sensitivities(c.y.tail<4>(), s);
    for (int col = 0; col < kNumDynamicParameters; ++col) {
      // d/dt (∂Q/∂q) must equal ∂(Q')/∂q = ½ (∂Q/∂q)∘(0,ω) + ½ Q∘(0, ∂ω/∂q).
      const Quaternion4 w4(0, c.y[0], c.y[1], c.y[2]);
      const Quaternion4 dw4(0, s(0, col), s(1, col), s(2, col));
      const Quaternion4 expected =
          0.5 * quaternion_multiply(dq.col(col), w4) + 0.5 * quaternion_multiply(c.y.tail<4>(), dw4);
      const Quaternion4 q_dot = dy.tail<4>();
      const Quaternion4 deta4(0, ds(3, col), ds(4, col), ds(5, col));
      const Quaternion4 got = 0.5 * quaternion_multiply(q_dot, Quaternion4(0, s(3, col), s(4, col), s(5, col))) +
                              0.5 * quaternion_multiply(c.y.tail<4>(), deta4);
      for (int i = 0; i < 4; ++i) EXPECT_NEAR(got[i], expected[i], 1e-12 * std::max(1.0, expected.norm()));
    }
  }
}

TEST(RotationalEquations, InitialSensitivitiesAreDerivativesOfTheLocalRotationVector) {
  const Quaternion4 q_ref = Eigen::Vector4d(0.3, -0.5, 0.7, 0.2).normalized();
  const TangentSensitivity s = RotationalEquations::initial_sensitivities();
  const Eigen::Matrix<double, 4, kNumDynamicParameters> dq = RotationalEquations::quaternion_sensitivities(q_ref, s);
  for (int k = 0; k < 3; ++k) {
    const double d = 1e-6;
    const Quaternion4 qp = quaternion_multiply(q_ref, quaternion_from_rotation_vector(d * Eigen::Vector3d::Unit(k)));
    const Quaternion4 qm = quaternion_multiply(q_ref, quaternion_from_rotation_vector(-d * Eigen::Vector3d::Unit(k)));
    const Quaternion4 fd = (qp - qm) / (2 * d);
    for (int i = 0; i < 4; ++i) EXPECT_NEAR(dq(i, k), fd[i], 1e-10);
    for (int i = 0; i < 3; ++i) EXPECT_EQ(s(i, k), 0.0);
  }
  EXPECT_TRUE(((s.block<3, 3>(0, 3) - Eigen::Matrix3d::Identity()).isZero(0)));
  EXPECT_TRUE((s.block<3, 3>(3, 3).isZero(0)));
  EXPECT_TRUE((s.rightCols<6>().isZero(0)));  // p1..3, λ, μ, ε start at zero
  EXPECT_TRUE((dq.rightCols<9>().isZero(0)));
}

}  // namespace
}  // namespace magrec
