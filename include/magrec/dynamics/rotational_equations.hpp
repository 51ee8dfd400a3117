// The seed's equations of rotational motion (docs/design.md §3) and their variational equations.
//
// Everything here speaks the seed's units (dynamics/seed_units.hpp): time in 1e3 s, ω in
// 1e-3 rad/s (body frame B), position in 1e6 m, field in nT, p in seed units; λ = I1/I3 and
// μ = (I2 − I3)/I1. The state is y = (ω1, ω2, ω3, Q0, Q1, Q2, Q3), Q scalar first mapping B to
// TEME (Y = C(Q) x). The body components of position and field are x = C(Q)ᵀ X, h° = C(Q)ᵀ H with
// X, H the TEME vectors and C(Q) the quadratic form of Q (not normalised; the equations preserve
// |Q| = 1, so no renormalisation is needed or done). ν = 3 μ_E / |X|⁵ uses the TEME position.
//
//   ω1' = μ(ω2ω3 − ν x2x3) + p2h°3 − p3h°2                             [+ ε if k = 1]
//   ω2' = (1−λ)/(1+λμ) (ω3ω1 − ν x3x1) + λ/(1+λμ) (p3h°1 − p1h°3)     [+ ε if k = 2]
//   ω3' = −(1−λ+λμ)(ω1ω2 − ν x1x2) + λ(p1h°2 − p2h°1)                 [+ ε if k = 3]
//   Q'  = ½ Q ∘ (0, ω)
// with ε = M_k / I_k the angular acceleration of a body-frame torque M_k e_k about principal
// axis k (optional; in seed units 1e-6 rad/s²), constant or a ramp in time: ε(t) = ε + ε̇ t with
// t since t1 (ε̇ in seed units 1e-9 rad/s³). It carries no λ, μ factor: Euler's equation
// I_k ω_k' = (I_i − I_j) ω_i ω_j + ... + M_k divided by I_k gives M_k / I_k itself.
//
// Sensitivities are carried in tangent form: for each of the 13 dynamic parameters
// q_j = (θ1..3, ω1..3(t1), p1..3, λ, μ, ε, ε̇) — the first 13 columns of ModelParameterIndex — the column
// s_j = (∂ω/∂q_j, η_j) with η_j the body-frame rotation vector of the attitude change,
// ∂Q/∂q_j = ½ Q ∘ (0, η_j). They obey
//   (∂ω/∂q)' = (∂ω'/∂ω) ∂ω/∂q + (∂ω'/∂η) η + ∂ω'/∂q,   η' = ∂ω/∂q − ω × η,
// with ∂x/∂η = [x×], ∂h°/∂η = [h°×] (x = C(Q)ᵀX turns by −η). Tangent form keeps |Q| = 1 exactly in
// the linearisation, matches the attitude parameterisation Q(t1) = Q_ref ∘ exp(δθ) (so the θ
// columns start as η = e_k) and costs 6×6 instead of 7×7 per column. ω(t1) and ε are in seed units
// here (the measurement model converts to rad/s, rad/s² and rad/s³); ∂ω'/∂ε = e_k, ∂ω'/∂ε̇ = t e_k,
// and the ε, ε̇ columns start at zero (and stay zero without a torque axis). Jacobians derived by hand (notes in the
// .cpp), checked against finite differences in tests/dynamics.
#pragma once

#include <Eigen/Core>

#include "magrec/frames/rotations.hpp"

namespace magrec {

using RotationalVector = Eigen::Matrix<double, 7, 1>;  // (ω [1e-3 rad/s], Q)
inline constexpr int kNumDynamicParameters = 13;       // θ1..3, ω1..3, p1..3, λ, μ, ε, ε̇
// Rows 0..2: ∂ω/∂q_j [seed units per unit of q_j]; rows 3..5: η_j [rad per unit of q_j].
// Row-major, so that each quantity's 13 derivatives are contiguous and the variational right-hand
// side runs as vectorised row operations.
template <int Cols>
using TangentSensitivityOf = Eigen::Matrix<double, 6, Cols, Eigen::RowMajor>;
using TangentSensitivity = TangentSensitivityOf<kNumDynamicParameters>;
// Without a torque (axis 0) the ε, ε̇ columns, the last two, stay zero: the first 11 are integrated alone.
inline constexpr int kNumTorqueFreeDynamicParameters = kNumDynamicParameters - 2;

// v_B = C(Q)ᵀ v_I with C(Q) = (Q0² − |q|²) I + 2 q qᵀ + 2 Q0 [q×] (exact rotation for unit Q).
Eigen::Vector3d body_from_teme(const Quaternion4& q, const Eigen::Vector3d& v_teme);
// ∂(C(Q)ᵀ v_I)/∂Q, 3×4 (columns Q0..Q3).
Eigen::Matrix<double, 3, 4> body_from_teme_jacobian(const Quaternion4& q, const Eigen::Vector3d& v_teme);

class RotationalEquations {
 public:
  // `gravity_gradient_torque = false` drops the ν terms (torque-free tests, dipole-only studies).
  // `torque_axis` 1..3 adds the angular acceleration `epsilon_seed` + `epsilon_rate_seed` t
  // [1e-6 rad/s², 1e-9 rad/s³, t in 1e3 s since t1] to that ω component; 0: none (both ignored).
  RotationalEquations(double lambda, double mu, const Eigen::Vector3d& p_seed, bool gravity_gradient_torque = true,
                      int torque_axis = 0, double epsilon_seed = 0.0, double epsilon_rate_seed = 0.0);

  // dy/dt [seed units] at time tau_seed since t1 [1e3 s] (it enters only through the torque ramp)
  // given the TEME position [1e6 m] and field [nT] at that instant.
  RotationalVector rhs(const RotationalVector& y, const Eigen::Vector3d& x_teme_Mm, const Eigen::Vector3d& h_teme_nT,
                       double tau_seed = 0.0) const;

  // The ω rows of the tangent Jacobian: ∂ω'/∂(ω, η) (3×6) and ∂ω'/∂(p1, p2, p3, λ, μ) (3×5);
  // ∂ω'/∂ε = e_k and ∂ω'/∂ε̇ = t e_k (torque_axis()).
  void jacobians(const RotationalVector& y, const Eigen::Vector3d& x_teme_Mm, const Eigen::Vector3d& h_teme_nT,
                 Eigen::Matrix<double, 3, 6>& dwdot_dstate, Eigen::Matrix<double, 3, 5>& dwdot_dparams) const;

  // dy/dt and ds/dt together; dy_dt is bit-for-bit rhs(y, ...). s and ds_dt are maps of
  // contiguous row-major 6×Cols storage (Map<...>(matrix.data()) for a TangentSensitivity): Cols is
  // 13, or 11 (the columns before ε, ε̇) for equations without a torque (std::logic_error otherwise).
  // Each column's derivative is the same arithmetic whichever Cols.
  template <int Cols>
  void rhs_with_sensitivities(const RotationalVector& y, Eigen::Map<const TangentSensitivityOf<Cols>> s,
                              const Eigen::Vector3d& x_teme_Mm, const Eigen::Vector3d& h_teme_nT, double tau_seed,
                              RotationalVector& dy_dt, Eigen::Map<TangentSensitivityOf<Cols>> ds_dt) const;

  // s(t1): ∂ω/∂ω(t1) = I (seed units), η for θ_k = e_k, the rest (ε's and ε̇'s columns included) zero.
  static TangentSensitivity initial_sensitivities();
  // ∂Q/∂q_j = ½ Q ∘ (0, η_j), 4×13.
  static Eigen::Matrix<double, 4, kNumDynamicParameters> quaternion_sensitivities(const Quaternion4& q,
                                                                                  const TangentSensitivity& s);

  double lambda() const { return lambda_; }
  double mu() const { return mu_; }
  int torque_axis() const { return torque_axis_; }
  double epsilon_seed() const { return epsilon_; }
  double epsilon_rate_seed() const { return epsilon_rate_; }

 private:
  struct Point;  // body vectors and cross terms at one state (defined in the .cpp)
  Point point(const RotationalVector& y, const Eigen::Vector3d& x_teme_Mm, const Eigen::Vector3d& h_teme_nT) const;
  RotationalVector rhs_at(const Point& pt, double tau_seed) const;
  void jacobians_at(const Point& pt, Eigen::Matrix<double, 3, 6>& dwdot_dstate,
                    Eigen::Matrix<double, 3, 5>& dwdot_dparams) const;

  double lambda_, mu_;
  Eigen::Vector3d p_;
  bool gravity_;
  int torque_axis_;      // 0: none, else 1..3
  double epsilon_;       // seed units (1e-6 rad/s²)
  double epsilon_rate_;  // seed units (1e-9 rad/s³)
  // ω'_i = a_i g_i + b_i τ_i with g the gyroscopic+gravity and τ the magnetic cross terms.
  double a1_, a2_, a3_, b2_, b3_;
  // Their derivatives with respect to λ and μ.
  double da2_dl_, da3_dl_, db2_dl_, da2_dm_, da3_dm_, db2_dm_;
};

}  // namespace magrec
