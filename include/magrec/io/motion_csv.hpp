// motion.csv (docs/design.md §4.4): the reconstructed motion at every measurement time.
//
// Columns: time, q0..q3 (B -> TEME, scalar first), omega1..omega3 (deg/s, body frame B), psi,
// theta, phi (deg, 3-1-3 Euler angles of B relative to the orbit frame Z), delta (deg, angle
// between the field and the dipole; empty when the dipole is zero), h1_model..h3_model (nT, device
// frame D, bias included), res1..res3 (nT, measured − model).
#pragma once

#include <string>
#include <vector>

#include <Eigen/Core>

#include "magrec/environment/session_environment.hpp"
#include "magrec/estimate/fit.hpp"
#include "magrec/frames/rotations.hpp"

namespace magrec {

struct MotionRecord {
  UtcInstant time;
  Quaternion4 q_body_to_teme;
  Eigen::Vector3d omega_body_rad_s;
  Eigen::Vector3d euler313_rad;     // ψ, θ, φ of B relative to Z
  double delta_rad = 0.0;           // NaN when p = 0
  Eigen::Vector3d h_model_device_nT;  // A h° + Δ
  Eigen::Vector3d residual_nT;        // measured − model
};

// Integrates the fitted motion and evaluates the orbit frame at every measurement time.
std::vector<MotionRecord> reconstruct_motion(const SessionEnvironment& environment, const MeasurementModel& model,
                                             const FitResult& result);

std::string format_motion_csv(const std::vector<MotionRecord>& records);

}  // namespace magrec
