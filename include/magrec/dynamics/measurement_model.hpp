// MeasurementModel: the forward model of docs/design.md §3 and its exact sensitivities.
//
// Given the rotational state at t1 and the model parameters, it integrates the seed's equations of
// motion (gravity-gradient and residual-dipole torques) together with their variational equations,
// and returns at each measurement time the state and the model measurement ĥ = A h°, h° the field
// in the body frame B, ĥ in the device frame D (nT, bias *not* included). With a Jacobian
// requested it also returns ∂ĥ/∂(the 16 parameters) in the order of `ModelParameterIndex`.
//
// Units at this interface: ω in rad/s (body frame B), p in the seed's units
// (0.1 g^-1/2 cm^1/2 s^-1; p_SI = 1000 p_seed A·m²/(kg·m²)), angles in rad, times in seconds
// since t1. The attitude perturbation is a body-frame rotation vector δθ (rad) about the given
// quaternion: Q(t1) = Q_ref ∘ exp(δθ), so the Jacobian columns kTheta1..3 are at δθ = 0.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "magrec/dynamics/device_matrix.hpp"
#include "magrec/environment/environment.hpp"
#include "magrec/frames/rotations.hpp"

namespace magrec {

struct ModelParameters {
  double lambda = 1.0;                                      // I1 / I3
  double mu = 0.0;                                          // (I2 - I3) / I1
  Eigen::Vector3d p_seed = Eigen::Vector3d::Zero();         // dipole / I1, seed units
  double gamma_rad = 0.0, alpha_rad = 0.0, beta_rad = 0.0;  // device matrix A = Ry(α) Rz(β) Rx(γ)
  // A body-frame torque M_k about principal axis `torque_axis` (1, 2 or 3), as the angular
  // acceleration it gives about that axis: epsilon = M_k / I_k [rad/s²] at t1 (M_k = epsilon I_k in
  // N·m with I_k in kg m²), changing linearly at epsilon_rate [rad/s³]: M_k(t)/I_k = epsilon +
  // epsilon_rate t, t in s since t1. torque_axis = 0: no such torque (both are then ignored and
  // reported as 0).
  double epsilon_rad_s2 = 0.0;
  double epsilon_rate_rad_s3 = 0.0;
  int torque_axis = 0;
  // Model switch, not a fitted parameter: false drops the gravity-gradient torque (tests, studies).
  bool gravity_gradient_torque = true;
};

struct RotationalState {
  Eigen::Vector3d omega_body_rad_s = Eigen::Vector3d::Zero();
  Quaternion4 q_body_to_teme = Quaternion4(1, 0, 0, 0);  // scalar first, unit
};

// Columns of the Jacobian (and the order of the 16 degrees of freedom everywhere in magrec).
enum ModelParameterIndex : int {
  kTheta1 = 0,
  kTheta2,
  kTheta3,  // attitude at t1: body-frame rotation vector [rad]
  kOmega1,
  kOmega2,
  kOmega3,  // ω(t1), body frame [rad/s]
  kP1,
  kP2,
  kP3,  // dipole / I1 [seed units]
  kLambda,
  kMu,           // inertia ratios [1]
  kEpsilon,      // torque / I_k about ModelParameters::torque_axis at t1 [rad/s²]
  kEpsilonRate,  // its rate of change [rad/s³]
  kGamma,
  kAlpha,
  kBeta,  // device-matrix angles [rad]
  kNumModelParameters
};

// DOP853 (integrate/dop853.hpp) on the state (ω in 1e-3 rad/s, Q) in seed units. Error control is
// on the 7 state components only, weighted by the vector norms: sk = atol + rtol |ω| for the ω
// components and atol + rtol |Q| for the quaternion. The model error scales linearly with rtol.
// The defaults give ≤ 1e-4 nT on 3.6-h sessions at a few deg/s and ≤ 0.05 nT on 12-h sessions at
// 0.01..100 deg/s against a 100x tighter run (tests/dynamics/test_integration_accuracy.cpp); the
// worst 12-h case is a slow (1 deg/s) dipole-driven tumble that amplifies any error ~1e3-fold in
// its last hours, which is what sets rtol (1e-11 would give 0.2 nT there, 1e-4 nT elsewhere).
struct IntegratorOptions {
  double relative_tolerance = 2e-12;
  double absolute_tolerance = 2e-14;    // in the integrator's scaled (seed) units
  double max_step_s = 0.0;              // 0: no limit beyond the integrator's own control
  std::int64_t max_steps = 20'000'000;  // beyond this the integration is a NumericalError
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
  const IntegratorOptions& options() const;
  // The same model with other integrator options (the environment shared, the times copied).
  MeasurementModel with_options(const IntegratorOptions& options) const;

  // State at every measurement time (no sensitivities). The initial quaternion is normalised on
  // entry (InputError if it is zero); nothing is renormalised afterwards (|Q| drifts by
  // ≲ 1e-9 over 12 h at the defaults).
  // Throws NumericalError if the integration diverges (non-finite values, step-size underflow,
  // more than IntegratorOptions::max_steps steps). Thread-safe: const calls share no mutable state.
  std::vector<RotationalState> propagate(const RotationalState& initial, const ModelParameters& params) const;

  // ĥ in D [nT], column n for time n; if `jacobian` is non-null it is resized to 3N x 16 with row
  // 3n+i holding ∂ĥ_i(t_n)/∂(parameter) for the columns of ModelParameterIndex. Without a torque
  // axis (params.torque_axis = 0) the ε and ε̇ columns are zero.
  // If `states` is non-null it receives the states as propagate() would. The states and ĥ are
  // bit-identical with and without the Jacobian (error control is on the state only).
  void predict(const RotationalState& initial, const ModelParameters& params, Eigen::Matrix3Xd& h_device_nT,
               Eigen::MatrixXd* jacobian = nullptr, std::vector<RotationalState>* states = nullptr) const;

  // predict() with the Jacobian handed over in blocks of at most `block_samples` consecutive
  // samples instead of one 3N x 16 matrix (72 MB at N = 200 000): on_block(first, rows), in time
  // order, rows 3n..3n+2 of `rows` those of sample first + n, the same values as predict()'s. ĥ is
  // complete when the last block is handed over, and ĥ(t_n) already when n's block is.
  using JacobianBlockSink =
      std::function<void(std::size_t first_sample, const Eigen::Ref<const Eigen::MatrixXd>& rows)>;
  void predict_in_blocks(const RotationalState& initial, const ModelParameters& params, Eigen::Matrix3Xd& h_device_nT,
                         std::size_t block_samples, const JacobianBlockSink& on_block) const;

  // The angular velocity a gyro aligned with the magnetometer sees, ω_D = A ω_B [rad/s], column n
  // for time n; if `jacobian` is non-null it is resized to 3N x 16 with row 3n+i holding
  // ∂ω_D,i(t_n)/∂(parameter) for the columns of ModelParameterIndex (same units as predict()'s).
  // The states are those of propagate() (the same steps).
  void predict_rates(const RotationalState& initial, const ModelParameters& params,
                     Eigen::Matrix3Xd& omega_device_rad_s, Eigen::MatrixXd* jacobian = nullptr) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// device_matrix(γ, α, β): declared in dynamics/device_matrix.hpp (included above).

}  // namespace magrec
