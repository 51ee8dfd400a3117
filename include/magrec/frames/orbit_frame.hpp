// The quasi-inertial orbit frame Z of docs/design.md §2.1, built from an inertial (TEME) position and
// velocity: Z2 along the orbital angular momentum r × v; Z3 along the line of nodes towards the
// ascending node, unit(k × Z2) with k the TEME pole; Z1 = Z2 × Z3.
// Also the rotating local-vertical/local-horizontal frame L of spacecraft attitude practice
// (Wertz, "Spacecraft Attitude Determination and Control" §2; the ISS/CCSDS LVLH): L3 = −r̂ (to
// nadir), L2 = −unit(r × v) (opposite the orbit normal), L1 = L2 × L3 (along the velocity for a
// circular orbit, within the flight-path angle otherwise). It is not RSW/RIC (x radial outwards).
#pragma once

#include <Eigen/Core>

namespace magrec {

// Matrix whose columns are Z1, Z2, Z3 in TEME components, so r_teme = M r_Z.
// Throws NumericalError for a degenerate state (r ∥ v, or an equatorial orbit where the line of
// nodes is undefined).
Eigen::Matrix3d orbit_frame_to_teme(const Eigen::Vector3d& r_teme, const Eigen::Vector3d& v_teme);

// Matrix whose columns are L1, L2, L3 in the components of the frame of r and v (TEME, or any
// other inertial frame), so r_frame = M r_L. Throws NumericalError when r ∥ v or r = 0.
Eigen::Matrix3d lvlh_to_inertial(const Eigen::Vector3d& r, const Eigen::Vector3d& v);

}  // namespace magrec
