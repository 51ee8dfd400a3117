// The device matrix A of docs/design.md §2.2 (h_D = A h_B) and its partial derivatives.
//
// A = Ry(α) Rz(β) Rx(γ) with the right-handed active rotations of frames/rotations.hpp, so
// a11 = cos α cos β, a21 = sin β, a31 = −sin α cos β. Angles in radians; A is dimensionless.
#pragma once

#include <Eigen/Core>

namespace magrec {

// A = Ry(α) Rz(β) Rx(γ), h_D = A h_B.
Eigen::Matrix3d device_matrix(double gamma_rad, double alpha_rad, double beta_rad);

// ∂A/∂γ, ∂A/∂α, ∂A/∂β [1/rad].
struct DeviceMatrixPartials {
  Eigen::Matrix3d d_gamma, d_alpha, d_beta;
};
DeviceMatrixPartials device_matrix_partials(double gamma_rad, double alpha_rad, double beta_rad);

}  // namespace magrec
