// The reconstruction's ω against a gyro, bias fitted (gyro_check.hpp). Units: rad/s, s.
#include "magrec/estimate/gyro_check.hpp"

#include <fmt/format.h>

#include "magrec/core/error.hpp"
#include "magrec/dynamics/device_matrix.hpp"

namespace magrec {

GyroComparison compare_with_gyro(std::shared_ptr<const Environment> environment, const IntegratorOptions& integrator,
                                 double span_s, const RotationalState& initial, const ModelParameters& parameters,
                                 const std::vector<double>& gyro_times_s,
                                 const Eigen::Matrix3Xd& omega_gyro_device_rad_s) {
  if (omega_gyro_device_rad_s.cols() != static_cast<Eigen::Index>(gyro_times_s.size()))
    throw InputError(
        fmt::format("gyro: {} rate columns for {} times", omega_gyro_device_rad_s.cols(), gyro_times_s.size()));
  GyroComparison out;
  for (std::size_t k = 0; k < gyro_times_s.size(); ++k) {
    const double t = gyro_times_s[k];
    if (t < 0.0 || t > span_s || (!out.times_s.empty() && t <= out.times_s.back())) continue;
    out.times_s.push_back(t);
    out.used.push_back(k);
  }
  const auto m = static_cast<Eigen::Index>(out.times_s.size());
  if (m < 2) throw InputError(fmt::format("gyro: only {} samples inside the fitted interval [0, {:.1f}] s", m, span_s));
  const MeasurementModel model(std::move(environment), out.times_s, integrator);
  const std::vector<RotationalState> states = model.propagate(initial, parameters);
  const Eigen::Matrix3d a = device_matrix(parameters.gamma_rad, parameters.alpha_rad, parameters.beta_rad);
  out.omega_model_device_rad_s.resize(3, m);
  out.omega_gyro_device_rad_s.resize(3, m);
  for (Eigen::Index k = 0; k < m; ++k) {
    out.omega_model_device_rad_s.col(k) = a * states[static_cast<std::size_t>(k)].omega_body_rad_s;
    out.omega_gyro_device_rad_s.col(k) =
        omega_gyro_device_rad_s.col(static_cast<Eigen::Index>(out.used[static_cast<std::size_t>(k)]));
  }
  const Eigen::Matrix3Xd difference = out.omega_gyro_device_rad_s - out.omega_model_device_rad_s;
  out.bias_rad_s = difference.rowwise().mean();
  out.omega_gyro_device_rad_s.colwise() -= out.bias_rad_s;
  const Eigen::Matrix3Xd residual = out.omega_gyro_device_rad_s - out.omega_model_device_rad_s;
  for (int i = 0; i < 3; ++i) out.rms_rad_s[i] = std::sqrt(residual.row(i).squaredNorm() / static_cast<double>(m));
  return out;
}

}  // namespace magrec
