// Rotation matrices, scalar-first quaternions and 3-1-3 Euler angles in the conventions of
// docs/design.md §2.
//
// Rx, Ry, Rz are the usual right-handed *active* rotations (Rz(a) = [[c,-s,0],[s,c,0],[0,0,1]]).
// A quaternion Q = (Q0, Q1, Q2, Q3), scalar first, maps body components to inertial ones:
// (0, Y) = Q ∘ (0, x) ∘ Q⁻¹, i.e. Y = C(Q) x. Angles in radians.
#pragma once

#include <Eigen/Core>

namespace magrec {

using Quaternion4 = Eigen::Vector4d;  // (Q0, Q1, Q2, Q3), scalar first

// The cross-product matrix [v×]: cross_matrix(v) * u = v × u (inline: used in the dynamics' hot path).
inline Eigen::Matrix3d cross_matrix(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0.0, -v[2], v[1], v[2], 0.0, -v[0], -v[1], v[0], 0.0;
  return m;
}

Eigen::Matrix3d rotation_x(double angle_rad);
Eigen::Matrix3d rotation_y(double angle_rad);
Eigen::Matrix3d rotation_z(double angle_rad);

// Hamilton product a ∘ b (scalar first).
Quaternion4 quaternion_multiply(const Quaternion4& a, const Quaternion4& b);
Quaternion4 quaternion_conjugate(const Quaternion4& q);
// C(Q): the matrix with Y = C(Q) x for (0,Y) = Q∘(0,x)∘Q⁻¹. `q` must be unit.
Eigen::Matrix3d quaternion_to_matrix(const Quaternion4& q);
// The unit quaternion (Q0 >= 0) of a proper orthogonal matrix (Shepperd's method).
Quaternion4 matrix_to_quaternion(const Eigen::Matrix3d& c);
// exp of a rotation vector φ (rad): (cos(|φ|/2), sin(|φ|/2) φ/|φ|), exact near φ = 0.
Quaternion4 quaternion_from_rotation_vector(const Eigen::Vector3d& phi_rad);

// 3-1-3 Euler angles (ψ, θ, φ) with M = Rz(ψ) Rx(θ) Rz(φ); θ in [0, π], ψ, φ in (-π, π].
// At θ = 0 or π (gimbal lock) φ is set to 0 and ψ carries the whole rotation.
Eigen::Vector3d euler313_from_matrix(const Eigen::Matrix3d& m);
Eigen::Matrix3d matrix_from_euler313(double psi_rad, double theta_rad, double phi_rad);

}  // namespace magrec
