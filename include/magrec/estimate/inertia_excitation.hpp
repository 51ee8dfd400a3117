// Does the reconstructed motion excite the inertia ratios? Euler's equations act on ω only through
// ω × Iω, which vanishes when ω lies along a principal axis. When ω stays within a few degrees of
// one body direction over the whole session (a steady spin), λ and μ act on the motion only
// through that small nutation: the data constrain them weakly, and bodies far apart can fit about
// equally well (on SUCHAI-3's 10-min window a near-sphere, λ 0.98, and the CAD body, λ 5.6, give
// the same σ). The formal σ of λ and μ are then the local curvature at the minimum found, not the
// distance to such an alternative, and nothing in the covariance says so. This measure says it:
// the half-angle of the cone ω_B(t) sweeps about its mean direction.
//
// Units: degrees; ω in rad/s, body frame B.
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "magrec/dynamics/measurement_model.hpp"

namespace magrec {

// Below this cone half-angle the inertia is called weakly determined (a warning, not a verdict:
// the residuals may be as good as the noise).
inline constexpr double kWeakInertiaExcitationDeg = 5.0;

struct InertiaExcitation {
  double cone_half_angle_deg = 0.0;  // max over the session of the angle between ω_B(t) and its mean direction
  Eigen::Vector3d mean_direction_body = Eigen::Vector3d::Zero();  // that mean direction (unit; 0 without ω)
  bool weak = false;    // below kWeakInertiaExcitationDeg while λ or μ is free
  std::string warning;  // one sentence when weak
};

// `states` the reconstructed motion at the session's times; `inertia_free`: λ or μ was estimated
// (a held inertia needs no warning). A state with ω = 0 is left out; none left: angle 0.
InertiaExcitation inertia_excitation(const std::vector<RotationalState>& states, bool inertia_free);

// Beyond this angle between a steady spin's axis and the torque's principal axis, the torque is
// called transverse to the spin.
inline constexpr double kTransverseTorqueDeg = 45.0;

// A torque about principal axis `torque_axis` (1-3; 0: none) of a fit whose ω stays within
// kWeakInertiaExcitationDeg of one body direction: one sentence when that direction is more than
// kTransverseTorqueDeg from the axis, "" otherwise. `device_from_body` is A (h_D = A h_B), to
// name the device axis of the spin. In a blind fit the principal axes are numbered by the
// body-frame convention (body_frame_convention.hpp), so `--torque-axis 2` chosen for a device's
// spin axis 2 can end up about another body axis, with an ε that is not the spin-axis torque.
std::string transverse_torque_warning(const InertiaExcitation& excitation, int torque_axis,
                                      const Eigen::Matrix3d& device_from_body);

}  // namespace magrec
