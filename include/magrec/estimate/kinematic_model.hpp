// KinematicModel: rigid rotation at a constant body rate, a ForwardModel needing no integration.
//
// With ω constant in the body frame B the attitude is Q(t) = Q(t1) ∘ exp(ω t), so the model
// measurement is ĥ(t) = A Exp(ω t)ᵀ C(Q1)ᵀ h_I(t) (nT, device frame D; h_I the field in TEME,
// Exp the rotation matrix of a rotation vector). It is exact for torque-free rotation about a
// principal axis and a good approximation of any motion over a short window; the global search
// uses it for its first stage. The Jacobian columns of θ, ω, γ, α, β are analytic; those of
// p, λ, μ are zero (the caller fixes them). Times in s since t1, ω in rad/s.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "magrec/dynamics/device_matrix.hpp"
#include "magrec/environment/environment.hpp"
#include "magrec/estimate/forward_model.hpp"

namespace magrec {

class KinematicModel final : public ForwardModel {
 public:
  // Samples the field from `environment` at `times_s`.
  KinematicModel(const Environment& environment, std::vector<double> times_s);
  // Field given directly: column n of `h_teme_nT` at times_s[n].
  KinematicModel(UtcInstant t1, std::vector<double> times_s, Eigen::Matrix3Xd h_teme_nT);

  UtcInstant t1() const override { return t1_; }
  const std::vector<double>& times_s() const override { return times_s_; }
  const Eigen::Matrix3Xd& h_teme_nT() const { return h_teme_nT_; }
  void predict(const RotationalState& initial, const ModelParameters& params, Eigen::Matrix3Xd& h_device_nT,
               Eigen::MatrixXd* jacobian) const override;

 private:
  UtcInstant t1_;
  std::vector<double> times_s_;
  Eigen::Matrix3Xd h_teme_nT_;
};

// Rotation matrix of a rotation vector (Rodrigues), and the right Jacobian of SO(3):
// Exp(φ + δ) ≈ Exp(φ) Exp(J_r(φ) δ).
Eigen::Matrix3d rotation_matrix_from_vector(const Eigen::Vector3d& phi_rad);
Eigen::Matrix3d so3_right_jacobian(const Eigen::Vector3d& phi_rad);
// The device matrix and its partials: dynamics/device_matrix.hpp.

}  // namespace magrec
