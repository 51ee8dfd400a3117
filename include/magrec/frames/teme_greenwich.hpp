// Rotation between TEME (SGP4's inertial frame I: true equator, mean equinox of date) and the
// Greenwich Earth-fixed frame G, as docs/design.md §2.1 fixes it: r_I = Rz(θ) r_G with θ = GMST
// (IAU-82, as in SGP4), UT1 = UTC + dut1_s. Polar motion is neglected.
#pragma once

#include <Eigen/Core>

#include "magrec/time/utc_instant.hpp"

namespace magrec {

// M with r_teme = M r_greenwich, M = [[c,-s,0],[s,c,0],[0,0,1]], c = cos θ, s = sin θ.
Eigen::Matrix3d greenwich_to_teme(const UtcInstant& t, double dut1_s = 0.0);
// The same matrix for a given GMST angle [rad].
Eigen::Matrix3d greenwich_to_teme_from_gmst(double gmst_rad);

// Earth-fixed velocity from TEME position/velocity: v_G = Mᵀ (v_I − ω_E × r_I), with
// ω_E = 7.2921158553e-5 rad/s along the pole (the time derivative of IAU-82 GMST).
Eigen::Vector3d teme_velocity_to_greenwich_km_s(const Eigen::Vector3d& r_teme_km, const Eigen::Vector3d& v_teme_km_s,
                                                const Eigen::Matrix3d& greenwich_to_teme);

}  // namespace magrec
