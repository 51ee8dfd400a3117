// The cone ω_B(t) sweeps about its mean direction, and the warning when it is too narrow for the
// inertia ratios to be determined (inertia_excitation.hpp). Units: degrees, rad/s.
#include "magrec/estimate/inertia_excitation.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/Geometry>

namespace magrec {

InertiaExcitation inertia_excitation(const std::vector<RotationalState>& states, bool inertia_free) {
  InertiaExcitation out;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const RotationalState& s : states)
    if (s.omega_body_rad_s.norm() > 0.0) mean += s.omega_body_rad_s.normalized();
  if (!(mean.norm() > 0.0)) return out;
  mean.normalize();
  out.mean_direction_body = mean;
  double widest = 0.0;
  for (const RotationalState& s : states) {
    const double n = s.omega_body_rad_s.norm();
    if (!(n > 0.0)) continue;
    const double c = std::clamp(s.omega_body_rad_s.dot(mean) / n, -1.0, 1.0);
    // atan2 of |u × v| and u · v keeps small angles accurate.
    widest = std::max(widest, std::atan2(s.omega_body_rad_s.cross(mean).norm() / n, c));
  }
  out.cone_half_angle_deg = widest * 180.0 / std::numbers::pi;
  out.weak = inertia_free && out.cone_half_angle_deg < kWeakInertiaExcitationDeg;
  if (out.weak)
    out.warning = fmt::format(
        "the inertia ratios are weakly determined: omega stays within {:.2f} deg of one body direction over the "
        "session (a steady spin), so lambda and mu act on the motion only through that small nutation and other "
        "bodies may fit about as well; their sigma is the local curvature, not the distance to such an alternative "
        "(if the inertia is known, hold it: --fix lambda=..,mu=.. or --inertia-kg-m2 I1,I2,I3)",
        out.cone_half_angle_deg);
  return out;
}

std::string transverse_torque_warning(const InertiaExcitation& excitation, int torque_axis,
                                      const Eigen::Matrix3d& device_from_body) {
  const Eigen::Vector3d& spin = excitation.mean_direction_body;
  if (torque_axis < 1 || torque_axis > 3 || !(spin.norm() > 0.0) ||
      !(excitation.cone_half_angle_deg < kWeakInertiaExcitationDeg))
    return "";
  const double angle_deg = std::acos(std::clamp(std::abs(spin[torque_axis - 1]), 0.0, 1.0)) * 180.0 / std::numbers::pi;
  if (!(angle_deg > kTransverseTorqueDeg)) return "";
  Eigen::Index body_axis = 0;
  spin.cwiseAbs().maxCoeff(&body_axis);
  Eigen::Index device_axis = 0;
  (device_from_body * spin).cwiseAbs().maxCoeff(&device_axis);
  return fmt::format(
      "the constant torque is about body axis {} but the spin is {:.1f} deg from it (omega stays within {:.2f} deg "
      "of a direction closest to body axis {}, device axis {}): epsilon is a torque across the spin, not about it; "
      "the principal axes of a blind fit are numbered by the body-frame convention, not by the device (fit again "
      "with --torque-axis {} for a torque about the spin)",
      torque_axis, angle_deg, excitation.cone_half_angle_deg, body_axis + 1, device_axis + 1, body_axis + 1);
}

}  // namespace magrec
