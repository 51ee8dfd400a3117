// The onboard gyro as data in the fit (`magrec fit --use-gyro`, issue 14 item 2b): its rates join
// the magnetometer in the functional, with their own noise and their own constant bias.
//
// Model: the gyro, aligned with the magnetometer, measures ω_g(t) = A ω_B(t) + b_g + noise in the
// device frame D [rad/s], b_g a constant bias. The fit minimises
//   Φ_m + (σ_m/σ_g)² Σ |P(ω_g − A ω_B)|²,
// P removing the per-axis mean (b_g eliminated exactly, as the magnetometer's bias is), σ_m the
// magnetometer's residual σ [nT] and σ_g the gyro's white noise per axis [rad/s]. Given σ_g the
// weight is fixed; without it σ_g is estimated with σ_m, each iterated to its residual RMS at the
// solution (variance components), so that neither sensor is weighed on the other's word.
// The formal covariance is then (J_mᵀJ_m/σ_m² + J_gᵀJ_g/σ_g²)⁻¹; Φ and σ_nT of the fit stay the
// magnetometer's.
#pragma once

#include <Eigen/Core>
#include <limits>
#include <memory>
#include <vector>

#include "magrec/dynamics/measurement_model.hpp"
#include "magrec/environment/environment.hpp"

namespace magrec {

struct GyroData {
  std::shared_ptr<const MeasurementModel> model;  // on the gyro's sample times [s since t1]
  Eigen::Matrix3Xd omega_device_rad_s;            // measured, one column per sample
  double sigma_rad_s = 0.0;                       // the gyro's noise per axis; 0: estimated by the fit
};

// The gyro data on `environment` (times s since its t1, increasing, ≥ 0). Throws InputError for
// fewer than 2 samples, non-finite rates, a size mismatch or σ < 0.
std::shared_ptr<const GyroData> make_gyro_data(std::shared_ptr<const Environment> environment,
                                               std::vector<double> times_s, Eigen::Matrix3Xd omega_device_rad_s,
                                               const IntegratorOptions& integrator, double sigma_rad_s = 0.0);

// What the fit made of the gyro (FitResult::gyro; `used` false without one).
struct GyroFusionResult {
  static constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
  bool used = false;
  int samples = 0;
  bool sigma_estimated = false;  // σ_g from the residuals (true) or given
  double sigma_rad_s = kNaN;     // σ_g in force at the solution
  // √(Σ |P e|² / (3M − 3)) of the gyro residuals at the solution [rad/s] (equals σ_g when estimated).
  double residual_sigma_rad_s = kNaN;
  double weight_nT_per_rad_s = kNaN;  // σ_m / σ_g: a gyro residual of 1 rad/s counts as this many nT
  int weight_passes = 0;              // solves until the weights settled
  Eigen::Vector3d bias_rad_s = Eigen::Vector3d::Constant(kNaN);        // b_g, device frame
  Eigen::Vector3d bias_sigma_rad_s = Eigen::Vector3d::Constant(kNaN);  // its formal σ
  Eigen::Vector3d rms_rad_s = Eigen::Vector3d::Constant(kNaN);         // RMS of P e per axis
  // The gyro's share of the information: σ of each free parameter from the magnetometer alone
  // (NaN where it does not determine it), in FitResult::parameter_order.
  std::vector<double> sigma_magnetometer_only;
};

}  // namespace magrec
