// The attitude manifold for Ceres: a unit scalar-first quaternion Q (B -> TEME) with the
// body-frame increment Q ⊕ δθ = Q ∘ exp(δθ), δθ a rotation vector in rad (docs/design.md §2.2 and the
// MeasurementModel's θ columns). Ceres' own QuaternionManifold perturbs on the left with half the
// angle convention, so it is not used.
//
// Ceres multiplies the cost function's ambient Jacobian (∂r/∂Q, 4 columns) by PlusJacobian
// M = ½ L(Q) [0; I₃] (L(Q) the orthogonal left-multiplication matrix). The model gives ∂r/∂δθ
// directly; `ambient_from_tangent` turns it into a 4-column matrix G with G M = ∂r/∂δθ exactly,
// using MᵀM = ¼ I₃: G = 4 (∂r/∂δθ) Mᵀ.
#pragma once

#include <ceres/manifold.h>

#include <Eigen/Core>

namespace magrec::detail {

class BodyRotationManifold final : public ceres::Manifold {
 public:
  int AmbientSize() const override { return 4; }
  int TangentSize() const override { return 3; }
  bool Plus(const double* x, const double* delta, double* x_plus_delta) const override;
  bool PlusJacobian(const double* x, double* jacobian) const override;
  bool Minus(const double* y, const double* x, double* y_minus_x) const override;
  bool MinusJacobian(const double* x, double* jacobian) const override;
};

// M = ∂(Q ∘ exp(δθ))/∂δθ at δθ = 0 (4 x 3).
Eigen::Matrix<double, 4, 3> plus_jacobian(const Eigen::Vector4d& q);

// Writes G = 4 J_theta Mᵀ (rows x 4) into a row-major buffer.
void ambient_from_tangent(const Eigen::MatrixXd& j_theta, const Eigen::Vector4d& q, double* row_major_out);

}  // namespace magrec::detail
