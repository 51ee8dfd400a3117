// MeasurementModel: the forward model of DESIGN.md §3 and its exact sensitivities.
//
// Given the rotational state at t1 and the model parameters, it integrates the seed's equations of
// motion (gravity-gradient and residual-dipole torques) together with their variational equations,
// and returns at each measurement time the state and the model measurement ĥ = A h°, h° the field
// in the body frame B, ĥ in the device frame D (nT, bias *not* included). With a Jacobian
// requested it also returns ∂ĥ/∂(the 14 free parameters) in the order of `ModelParameterIndex`.
//
// Units at this interface: ω in rad/s (body frame B), p in the seed's units
// (0.1 g^-1/2 cm^1/2 s^-1; p_SI = 1000 p_seed A·m²/(kg·m²)), angles in rad, times in seconds
// since t1. The attitude perturbation is a body-frame rotation vector δθ (rad) about the given
// quaternion: Q(t1) = Q_ref ∘ exp(δθ), so the Jacobian columns kTheta1..3 are at δθ = 0.
#pragma once

#include <memory>
#include <vector>

#include <Eigen/Core>

#include "magrec/environment/environment.hpp"
#include "magrec/frames/rotations.hpp"

namespace magrec {

struct ModelParameters {
  double lambda = 1.0;  // I1 / I3
  double mu = 0.0;      // (I2 - I3) / I1
  Eigen::Vector3d p_seed = Eigen::Vector3d::Zero();  // dipole / I1, seed units
  double gamma_rad = 0.0, alpha_rad = 0.0, beta_rad = 0.0;  // device matrix A = Ry(α) Rz(β) Rx(γ)
};

struct RotationalState {
  Eigen::Vector3d omega_body_rad_s = Eigen::Vector3d::Zero();
  Quaternion4 q_body_to_teme = Quaternion4(1, 0, 0, 0);  // scalar first, unit
};

// Columns of the Jacobian (and the order of the 14 degrees of freedom everywhere in magrec).
enum ModelParameterIndex : int {
  kTheta1 = 0, kTheta2, kTheta3,  // attitude at t1: body-frame rotation vector [rad]
  kOmega1, kOmega2, kOmega3,      // ω(t1), body frame [rad/s]
  kP1, kP2, kP3,                  // dipole / I1 [seed units]
  kLambda, kMu,                   // inertia ratios [1]
  kGamma, kAlpha, kBeta,          // device-matrix angles [rad]
  kNumModelParameters
};

struct IntegratorOptions {
  double relative_tolerance = 1e-11;
  double absolute_tolerance = 1e-13;  // in the integrator's scaled (seed) units
  double max_step_s = 0.0;            // 0: no limit beyond the integrator's own control
};

class MeasurementModel {
 public:
  // `times_s`: strictly increasing measurement times in seconds since environment->t1(), first >= 0.
  MeasurementModel(std::shared_ptr<const Environment> environment, std::vector<double> times_s,
                   IntegratorOptions options = {});
  ~MeasurementModel();
  MeasurementModel(MeasurementModel&&) noexcept;
  MeasurementModel& operator=(MeasurementModel&&) noexcept;

  const std::vector<double>& times_s() const;
  const Environment& environment() const;

  // State at every measurement time (no sensitivities). Throws NumericalError if the integration
  // diverges (non-finite state or step size underflow).
  std::vector<RotationalState> propagate(const RotationalState& initial, const ModelParameters& params) const;

  // ĥ in D [nT], column n for time n; if `jacobian` is non-null it is resized to 3N x 14 with row
  // 3n+i holding ∂ĥ_i(t_n)/∂(parameter) for the columns of ModelParameterIndex.
  // If `states` is non-null it receives the states as propagate() would.
  void predict(const RotationalState& initial, const ModelParameters& params, Eigen::Matrix3Xd& h_device_nT,
               Eigen::MatrixXd* jacobian = nullptr, std::vector<RotationalState>* states = nullptr) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// A = Ry(α) Rz(β) Rx(γ), h_D = A h_B.
Eigen::Matrix3d device_matrix(double gamma_rad, double alpha_rad, double beta_rad);

}  // namespace magrec
