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

}  // namespace magrec
