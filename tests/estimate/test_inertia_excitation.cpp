// The cone the reconstructed ω_B sweeps (inertia_excitation.hpp) against the analytic motion of an
// axisymmetric torque-free body (ω3 constant, ω⊥ turning about the symmetry axis at a fixed angle
// atan(|ω⊥|/ω3)); a steady spin about a distinct major axis is weak, Aist's tumbling is not.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "example_session.hpp"
#include "magrec/estimate/inertia_excitation.hpp"

namespace magrec {
// Helpers under a name of their own (a unity build compiles several test files together).
namespace inertia_excitation_test {

constexpr double kDegree = std::numbers::pi / 180.0;

std::vector<RotationalState> excitation_motion(test::ExampleSpec spec) {
  spec.span_min = 30.0;
  spec.step_min_s = spec.step_max_s = 2.0;
  const test::ExampleSession s = test::make_example_session(spec);
  return s.model->propagate(s.truth.state, s.truth.parameters);
}

TEST(InertiaExcitation, AxisymmetricBodyGivesTheAnalyticConeAngle) {
  test::ExampleSpec spec;
  spec.lambda = 2.0;  // I1 = λ = 2, I2 = 1 + λμ = 2, I3 = 1: symmetric about axis 3
  spec.mu = 0.5;
  spec.p_seed = Eigen::Vector3d::Zero();  // no magnetic torque
  spec.omega_rad_s = Eigen::Vector3d(0.02, 0.0, 0.1);
  const std::vector<RotationalState> states = excitation_motion(spec);
  // ω3 constant and |ω⊥| constant (torque-free up to the gravity gradient, ~1e-3 of the terms).
  EXPECT_NEAR(states.back().omega_body_rad_s[2], 0.1, 1e-4);
  EXPECT_NEAR(states.back().omega_body_rad_s.head<2>().norm(), 0.02, 1e-4);
  const InertiaExcitation e = inertia_excitation(states, true);
  // ~14 precession periods (Ω = (I3 − I1)/I1 ω3 = −0.05 rad/s): the mean direction is the axis to
  // within ~0.1°.
  EXPECT_NEAR(e.cone_half_angle_deg, std::atan(0.2) / kDegree, 0.3);
  EXPECT_FALSE(e.weak);
  EXPECT_TRUE(e.warning.empty());
}

TEST(InertiaExcitation, SteadySpinAboutAMajorAxisIsWeakTumblingIsNot) {
  test::ExampleSpec spin;  // 56 deg/s about x2, the major axis (I = 1.5, 2.2, 1), 0.2 deg/s across
  spin.lambda = 1.5;
  spin.mu = 0.8;
  spin.omega_rad_s = Eigen::Vector3d(0.2, 56.0, -0.2) * kDegree;
  const InertiaExcitation weak = inertia_excitation(excitation_motion(spin), true);
  EXPECT_LT(weak.cone_half_angle_deg, 1.0);
  EXPECT_GT(weak.cone_half_angle_deg, 0.05);  // the nutation of the 0.2 deg/s components
  EXPECT_TRUE(weak.weak);
  EXPECT_NE(weak.warning.find("weakly determined"), std::string::npos) << weak.warning;
  // Held inertia: nothing to warn about.
  EXPECT_FALSE(inertia_excitation(excitation_motion(spin), false).weak);

  // SUCHAI-3's CAD ratios make I1 ≈ I2 (5.60, 5.61): about x2 the transverse rates swing widely
  // (6.6° here from 0.8 and −0.6 deg/s), which does excite the inertia.
  test::ExampleSpec cad = spin;
  cad.lambda = 5.598;
  cad.mu = 0.8227;
  cad.omega_rad_s = Eigen::Vector3d(0.8, 56.0, -0.6) * kDegree;
  EXPECT_GT(inertia_excitation(excitation_motion(cad), true).cone_half_angle_deg, 5.0);
  const InertiaExcitation aist = inertia_excitation(excitation_motion(test::ExampleSpec{}), true);
  EXPECT_GT(aist.cone_half_angle_deg, 20.0);
  EXPECT_FALSE(aist.weak);
  // No rotation: no direction, nothing said.
  EXPECT_EQ(inertia_excitation({RotationalState{}}, true).cone_half_angle_deg, 0.0);
}

// The steady spin above is about body axis 2: a torque about axis 2 is about the spin, one about
// axis 1 or 3 is across it (90°) and said so, naming the spin's body axis and, through A, its
// device axis (A a 90° turn about x3 here: body x2 reads on device axis 1).
TEST(InertiaExcitation, TorqueAcrossASteadySpinIsWarnedOf) {
  test::ExampleSpec spin;
  spin.lambda = 1.5;
  spin.mu = 0.8;
  spin.omega_rad_s = Eigen::Vector3d(0.2, 56.0, -0.2) * kDegree;
  const InertiaExcitation e = inertia_excitation(excitation_motion(spin), true);
  ASSERT_LT(e.cone_half_angle_deg, kWeakInertiaExcitationDeg);
  EXPECT_NEAR(std::abs(e.mean_direction_body[1]), 1.0, 1e-4);
  EXPECT_NEAR(e.mean_direction_body.norm(), 1.0, 1e-12);
  Eigen::Matrix3d a;  // h_D = A h_B: body x2 -> device -x1, body x1 -> device x2
  a << 0, -1, 0, 1, 0, 0, 0, 0, 1;
  EXPECT_EQ(transverse_torque_warning(e, 2, a), "");
  EXPECT_EQ(transverse_torque_warning(e, 0, a), "");  // no torque
  for (int axis : {1, 3}) {
    const std::string w = transverse_torque_warning(e, axis, a);
    EXPECT_NE(w.find("about body axis " + std::to_string(axis) + " but the spin is 90.0 deg from it"),
              std::string::npos)
        << w;
    EXPECT_NE(w.find("closest to body axis 2, device axis 1"), std::string::npos) << w;
    EXPECT_NE(w.find("--torque-axis 2"), std::string::npos) << w;
  }
  // A tumbling body has no spin axis to compare with.
  const InertiaExcitation aist = inertia_excitation(excitation_motion(test::ExampleSpec{}), true);
  EXPECT_EQ(transverse_torque_warning(aist, 1, Eigen::Matrix3d::Identity()), "");
}

}  // namespace inertia_excitation_test
}  // namespace magrec
