// Body-frame (right) rotation-vector increments of a unit scalar-first quaternion, for Ceres.
// Angles in rad. See attitude_manifold.hpp.
#include "attitude_manifold.hpp"

#include <cmath>

#include "magrec/frames/rotations.hpp"

namespace magrec::detail {

namespace {

// L(q): q ∘ p = L(q) p.
Eigen::Matrix4d left_matrix(const Eigen::Vector4d& q) {
  Eigen::Matrix4d l;
  l << q[0], -q[1], -q[2], -q[3],  //
      q[1], q[0], -q[3], q[2],     //
      q[2], q[3], q[0], -q[1],     //
      q[3], -q[2], q[1], q[0];
  return l;
}

// Rotation vector of a unit quaternion (the shorter rotation).
Eigen::Vector3d log_quaternion(Eigen::Vector4d q) {
  if (q[0] < 0.0) q = -q;
  const Eigen::Vector3d v = q.tail<3>();
  const double s = v.norm();
  if (s < 1e-12) return 2.0 * v / std::max(q[0], 1e-300);
  const double angle = 2.0 * std::atan2(s, q[0]);
  return angle * v / s;
}

}  // namespace

bool BodyRotationManifold::Plus(const double* x, const double* delta, double* x_plus_delta) const {
  const Eigen::Vector4d q(x[0], x[1], x[2], x[3]);
  const Eigen::Vector3d d(delta[0], delta[1], delta[2]);
  Eigen::Vector4d r = quaternion_multiply(q, quaternion_from_rotation_vector(d));
  r /= r.norm();
  for (int i = 0; i < 4; ++i) x_plus_delta[i] = r[i];
  return std::isfinite(r[0]);
}

Eigen::Matrix<double, 4, 3> plus_jacobian(const Eigen::Vector4d& q) { return 0.5 * left_matrix(q).rightCols<3>(); }

bool BodyRotationManifold::PlusJacobian(const double* x, double* jacobian) const {
  const Eigen::Matrix<double, 4, 3> m = plus_jacobian(Eigen::Vector4d(x[0], x[1], x[2], x[3]));
  Eigen::Map<Eigen::Matrix<double, 4, 3, Eigen::RowMajor>> out(jacobian);
  out = m;
  return true;
}

bool BodyRotationManifold::Minus(const double* y, const double* x, double* y_minus_x) const {
  const Eigen::Vector4d qx(x[0], x[1], x[2], x[3]);
  const Eigen::Vector4d qy(y[0], y[1], y[2], y[3]);
  const Eigen::Vector3d d = log_quaternion(quaternion_multiply(quaternion_conjugate(qx), qy));
  for (int i = 0; i < 3; ++i) y_minus_x[i] = d[i];
  return true;
}

bool BodyRotationManifold::MinusJacobian(const double* x, double* jacobian) const {
  const Eigen::Matrix<double, 4, 3> m = plus_jacobian(Eigen::Vector4d(x[0], x[1], x[2], x[3]));
  Eigen::Map<Eigen::Matrix<double, 3, 4, Eigen::RowMajor>> out(jacobian);
  out = 4.0 * m.transpose();
  return true;
}

void ambient_from_tangent(const Eigen::MatrixXd& j_theta, const Eigen::Vector4d& q, double* row_major_out) {
  const Eigen::Matrix<double, 4, 3> m = plus_jacobian(q);
  Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, 4, Eigen::RowMajor>> out(row_major_out, j_theta.rows(), 4);
  out = 4.0 * j_theta * m.transpose();
}

}  // namespace magrec::detail
