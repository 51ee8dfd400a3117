// The quasi-inertial orbit frame Z of docs/design.md §2.1, built from an inertial (TEME) position and
// velocity: Z2 along the orbital angular momentum r × v; Z3 along the line of nodes towards the
// ascending node, unit(k × Z2) with k the TEME pole; Z1 = Z2 × Z3.
#pragma once

#include <Eigen/Core>

namespace magrec {

// Matrix whose columns are Z1, Z2, Z3 in TEME components, so r_teme = M r_Z.
// Throws NumericalError for a degenerate state (r ∥ v, or an equatorial orbit where the line of
// nodes is undefined).
Eigen::Matrix3d orbit_frame_to_teme(const Eigen::Vector3d& r_teme, const Eigen::Vector3d& v_teme);

}  // namespace magrec
