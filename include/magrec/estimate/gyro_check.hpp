// The reconstructed angular velocity against an onboard gyro (issue 14, item 2a): an independent
// check of a magnetometer-only reconstruction.
//
// The gyro measures ω in the sensor's frame, taken to be the magnetometer's device frame D, so the
// model's body-frame ω_B is compared as ω_D = A ω_B (A the fitted device matrix). The gyro's own
// constant bias is fitted (the mean difference) and removed; what remains is reported per axis as
// an RMS. Gyro samples outside the fitted interval are not used (the motion is only known there).
//
// Units: rad/s, s since the model's t1.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "magrec/dynamics/measurement_model.hpp"
#include "magrec/environment/environment.hpp"

namespace magrec {

struct GyroComparison {
  std::vector<double> times_s;                           // the gyro samples used (inside the fitted interval)
  std::vector<std::size_t> used;                         // their indices in the gyro input
  Eigen::Matrix3Xd omega_gyro_device_rad_s;              // measured, gyro bias removed
  Eigen::Matrix3Xd omega_model_device_rad_s;             // A ω_B of the reconstruction
  Eigen::Vector3d bias_rad_s = Eigen::Vector3d::Zero();  // mean(gyro − model), removed above
  Eigen::Vector3d rms_rad_s = Eigen::Vector3d::Zero();   // RMS of (gyro − bias − model) per axis
};

// `gyro_times_s` increasing (s since environment->t1()), `omega_gyro_device_rad_s` 3 x M. Samples
// outside [0, span_s] are skipped. Throws InputError when fewer than 2 samples remain.
GyroComparison compare_with_gyro(std::shared_ptr<const Environment> environment, const IntegratorOptions& integrator,
                                 double span_s, const RotationalState& initial, const ModelParameters& parameters,
                                 const std::vector<double>& gyro_times_s,
                                 const Eigen::Matrix3Xd& omega_gyro_device_rad_s);

}  // namespace magrec
