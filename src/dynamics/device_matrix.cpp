// Device matrix A = Ry(α) Rz(β) Rx(γ) and its angle derivatives (conventions in device_matrix.hpp).
#include "magrec/dynamics/device_matrix.hpp"

#include <cmath>

#include "magrec/frames/rotations.hpp"

namespace magrec {

namespace {
// Derivatives of the elementary rotations with respect to their angle.
Eigen::Matrix3d d_rotation_x(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Eigen::Matrix3d r;
  r << 0, 0, 0, 0, -s, -c, 0, c, -s;
  return r;
}
Eigen::Matrix3d d_rotation_y(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Eigen::Matrix3d r;
  r << -s, 0, c, 0, 0, 0, -c, 0, -s;
  return r;
}
Eigen::Matrix3d d_rotation_z(double a) {
  const double c = std::cos(a), s = std::sin(a);
  Eigen::Matrix3d r;
  r << -s, -c, 0, c, -s, 0, 0, 0, 0;
  return r;
}
}  // namespace

Eigen::Matrix3d device_matrix(double gamma_rad, double alpha_rad, double beta_rad) {
  return rotation_y(alpha_rad) * rotation_z(beta_rad) * rotation_x(gamma_rad);
}

DeviceMatrixPartials device_matrix_partials(double gamma_rad, double alpha_rad, double beta_rad) {
  const Eigen::Matrix3d ry = rotation_y(alpha_rad), rz = rotation_z(beta_rad), rx = rotation_x(gamma_rad);
  return {ry * rz * d_rotation_x(gamma_rad), d_rotation_y(alpha_rad) * rz * rx, ry * d_rotation_z(beta_rad) * rx};
}

}  // namespace magrec
