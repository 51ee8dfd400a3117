// Rotation matrices, quaternion algebra and 3-1-3 Euler angles (conventions in rotations.hpp).
#include "magrec/frames/rotations.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <Eigen/Dense>

namespace magrec {

Eigen::Matrix3d rotation_x(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Eigen::Matrix3d r;
  r << 1, 0, 0, 0, c, -s, 0, s, c;
  return r;
}

Eigen::Matrix3d rotation_y(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Eigen::Matrix3d r;
  r << c, 0, s, 0, 1, 0, -s, 0, c;
  return r;
}

Eigen::Matrix3d rotation_z(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Eigen::Matrix3d r;
  r << c, -s, 0, s, c, 0, 0, 0, 1;
  return r;
}

Quaternion4 quaternion_multiply(const Quaternion4& a, const Quaternion4& b) {
  return {a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3], a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
          a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1], a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]};
}

Quaternion4 quaternion_conjugate(const Quaternion4& q) { return {q[0], -q[1], -q[2], -q[3]}; }

Eigen::Matrix3d quaternion_to_matrix(const Quaternion4& q) {
  const double q0 = q[0], q1 = q[1], q2 = q[2], q3 = q[3];
  Eigen::Matrix3d c;
  c << q0 * q0 + q1 * q1 - q2 * q2 - q3 * q3, 2 * (q1 * q2 - q0 * q3), 2 * (q1 * q3 + q0 * q2), 2 * (q1 * q2 + q0 * q3),
      q0 * q0 - q1 * q1 + q2 * q2 - q3 * q3, 2 * (q2 * q3 - q0 * q1), 2 * (q1 * q3 - q0 * q2), 2 * (q2 * q3 + q0 * q1),
      q0 * q0 - q1 * q1 - q2 * q2 + q3 * q3;
  return c;
}

Quaternion4 matrix_to_quaternion(const Eigen::Matrix3d& c) {
  // Shepperd: pick the largest of 4 Q0², 4 Qi² to divide by.
  const double t0 = c.trace();
  const double t[4] = {t0, 2 * c(0, 0) - t0, 2 * c(1, 1) - t0, 2 * c(2, 2) - t0};
  int k = 0;
  for (int i = 1; i < 4; ++i)
    if (t[i] > t[k]) k = i;
  Quaternion4 q;
  const double s = 2.0 * std::sqrt(1.0 + t[k]);  // = 4 |Q_k|
  switch (k) {
    case 0:
      q << s / 4, (c(2, 1) - c(1, 2)) / s, (c(0, 2) - c(2, 0)) / s, (c(1, 0) - c(0, 1)) / s;
      break;
    case 1:
      q << (c(2, 1) - c(1, 2)) / s, s / 4, (c(0, 1) + c(1, 0)) / s, (c(0, 2) + c(2, 0)) / s;
      break;
    case 2:
      q << (c(0, 2) - c(2, 0)) / s, (c(0, 1) + c(1, 0)) / s, s / 4, (c(1, 2) + c(2, 1)) / s;
      break;
    default:
      q << (c(1, 0) - c(0, 1)) / s, (c(0, 2) + c(2, 0)) / s, (c(1, 2) + c(2, 1)) / s, s / 4;
      break;
  }
  if (q[0] < 0) q = -q;
  return q.normalized();
}

Quaternion4 quaternion_from_rotation_vector(const Eigen::Vector3d& phi) {
  const double angle = phi.norm();
  const double half = 0.5 * angle;
  // sin(half)/angle, with its series below 1e-4 rad (error < 1e-18).
  const double k = angle < 1e-4 ? 0.5 - angle * angle / 48.0 : std::sin(half) / angle;
  return {std::cos(half), k * phi[0], k * phi[1], k * phi[2]};
}

Eigen::Vector3d euler313_from_matrix(const Eigen::Matrix3d& m) {
  // M = Rz(ψ) Rx(θ) Rz(φ): M22 = cos θ, M02 = sin ψ sin θ, M12 = -cos ψ sin θ,
  // M20 = sin θ sin φ, M21 = sin θ cos φ.
  const double theta = std::acos(std::clamp(m(2, 2), -1.0, 1.0));
  const double s = std::hypot(m(0, 2), m(1, 2));
  if (s < 1e-12) {
    // Gimbal lock: only ψ ± φ is defined; put it all into ψ.
    const double psi = std::atan2(m(1, 0), m(0, 0));
    return {psi, m(2, 2) > 0 ? 0.0 : std::numbers::pi, 0.0};
  }
  return {std::atan2(m(0, 2), -m(1, 2)), theta, std::atan2(m(2, 0), m(2, 1))};
}

Eigen::Matrix3d matrix_from_euler313(double psi, double theta, double phi) {
  return rotation_z(psi) * rotation_x(theta) * rotation_z(phi);
}

}  // namespace magrec
