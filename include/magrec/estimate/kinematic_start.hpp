// The attitude and bias that best explain a window of data for a *given* constant body rate.
//
// Model (kinematic_model.hpp with A = I): h_n = E_n R v_n + Δ, E_n = Exp(ω t_n)ᵀ known, v_n the
// field in TEME, R = C(Q1)ᵀ (TEME -> body at t1) and Δ unknown. It is linear in (vec R, Δ): the
// 12-unknown least-squares solution (pseudo-inverse, so windows with little field variation are
// handled), projected on SO(3), is then refined by alternating exact steps — Δ = mean(h − E R v)
// and Wahba's problem for R (SVD of Σ u_n v_nᵀ with u_n = E_nᵀ (h_n − Δ), which keeps the norm
// because E_n is a rotation). No starting attitude is needed, which is what makes a grid over
// ω alone (not over SO(3) × ω) enough for the global search. Units: nT, s, rad/s.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "magrec/frames/rotations.hpp"

namespace magrec {

struct KinematicStart {
  Quaternion4 q_body_to_teme = Quaternion4(1, 0, 0, 0);  // Q(t1)
  Eigen::Vector3d bias_nT = Eigen::Vector3d::Zero();
  double phi_nT2 = 0.0;  // Σ |h − Δ − E R v|² over the samples used
};

// `h_device_nT`, `h_teme_nT`: 3 x M samples at `times_s` (s since t1). `alternations` refining
// steps after the linear solution.
KinematicStart kinematic_start(const std::vector<double>& times_s, const Eigen::Matrix3Xd& h_device_nT,
                               const Eigen::Matrix3Xd& h_teme_nT, const Eigen::Vector3d& omega_body_rad_s,
                               int alternations = 6);

// A direct estimate of a constant body rate from the first `count` samples, needing no field
// model and unaffected by the bias: for a rotation about n the chords d_k = h_{k+1} − h_k are
// perpendicular to n (n = the least-variance direction of the chords), successive chords turn by
// |ω| (t_{k+2} − t_k)/2 about n, and the sense of that turn gives the sign (the body sees the
// field turn backwards). Meaningful only while |ω| Δt < π and the field changes little over
// the samples. Returns zero when the chords do not define a plane.
Eigen::Vector3d chord_rate_estimate(const std::vector<double>& times_s, const Eigen::Matrix3Xd& h_device_nT,
                                    std::size_t count);

// The nearest rotation matrix (det +1) to `m` in the Frobenius norm.
Eigen::Matrix3d nearest_rotation(const Eigen::Matrix3d& m);

}  // namespace magrec
