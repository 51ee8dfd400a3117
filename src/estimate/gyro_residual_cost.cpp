// The gyro's residual block of a fit with --use-gyro, and the gyro data's construction; see
// gyro_residual_cost.hpp and magrec/estimate/gyro_fusion.hpp.
#include "gyro_residual_cost.hpp"

#include <fmt/format.h>

#include <cmath>

#include "magrec/core/error.hpp"

namespace magrec {

std::shared_ptr<const GyroData> make_gyro_data(std::shared_ptr<const Environment> environment,
                                               std::vector<double> times_s, Eigen::Matrix3Xd omega_device_rad_s,
                                               const IntegratorOptions& integrator, double sigma_rad_s) {
  if (omega_device_rad_s.cols() != static_cast<Eigen::Index>(times_s.size()))
    throw InputError(InputLocation{"", 0, "gyro"},
                     fmt::format("{} gyro rates for {} times", omega_device_rad_s.cols(), times_s.size()));
  if (times_s.size() < 2)
    throw InputError(InputLocation{"", 0, "gyro"},
                     fmt::format("{} gyro sample(s) inside the fitted interval: at least 2 are needed to use the gyro "
                                 "as data (its bias is estimated)",
                                 times_s.size()));
  if (!omega_device_rad_s.allFinite()) throw InputError(InputLocation{"", 0, "gyro"}, "a gyro rate is not finite");
  if (!(sigma_rad_s >= 0.0) || !std::isfinite(sigma_rad_s))
    throw InputError(InputLocation{"", 0, "gyro sigma"}, "must be > 0 (or 0: estimated from the residuals)");
  auto data = std::make_shared<GyroData>();
  data->model = std::make_shared<MeasurementModel>(std::move(environment), std::move(times_s), integrator);
  data->omega_device_rad_s = std::move(omega_device_rad_s);
  data->sigma_rad_s = sigma_rad_s;
  return data;
}

namespace detail {

GyroEvaluation evaluate_gyro(const GyroData& gyro, const RotationalState& state, const ModelParameters& params,
                             bool with_jacobian) {
  GyroEvaluation out;
  Eigen::Matrix3Xd omega_model;
  gyro.model->predict_rates(state, params, omega_model, with_jacobian ? &out.projected_jacobian : nullptr);
  out.residual_rad_s = gyro.omega_device_rad_s - omega_model;
  out.bias_rad_s = out.residual_rad_s.rowwise().mean();
  out.residual_rad_s.colwise() -= out.bias_rad_s;
  if (with_jacobian) {
    const Eigen::Index m = omega_model.cols();
    out.mean_jacobian = Eigen::MatrixXd::Zero(3, out.projected_jacobian.cols());
    for (Eigen::Index k = 0; k < m; ++k) out.mean_jacobian += out.projected_jacobian.middleRows<3>(3 * k);
    out.mean_jacobian /= static_cast<double>(m);
    for (Eigen::Index k = 0; k < m; ++k) out.projected_jacobian.middleRows<3>(3 * k) -= out.mean_jacobian;
  }
  return out;
}

double gyro_residual_sigma(const GyroEvaluation& e) {
  const double dof = 3.0 * static_cast<double>(e.residual_rad_s.cols()) - 3.0;
  return std::sqrt(e.residual_rad_s.squaredNorm() / dof);
}

GyroResidualCost::GyroResidualCost(const GyroData& gyro, const double* weight_nT_per_rad_s, bool inertia_k3,
                                   int torque_axis)
    : gyro_(gyro), weight_(weight_nT_per_rad_s), inertia_k3_(inertia_k3), torque_axis_(torque_axis) {
  set_num_residuals(static_cast<int>(3 * gyro.omega_device_rad_s.cols()));
  mutable_parameter_block_sizes()->push_back(4);
  for (int b = 0; b < kNumScalarBlocks; ++b) mutable_parameter_block_sizes()->push_back(1);
}

bool GyroResidualCost::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  Eigen::Vector4d q;
  Eigen::Matrix<double, kNumScalarBlocks, 1> x;
  RotationalState state;
  ModelParameters params;
  if (!read_model_blocks(parameters, inertia_k3_, torque_axis_, q, x, state, params)) return false;
  GyroEvaluation e;
  try {
    e = evaluate_gyro(gyro_, state, params, jacobians != nullptr);
  } catch (const NumericalError&) {
    return false;
  }
  const double w = *weight_;
  if (!e.residual_rad_s.allFinite()) return false;
  Eigen::Map<Eigen::VectorXd>(residuals, e.residual_rad_s.size()) =
      w * Eigen::Map<const Eigen::VectorXd>(e.residual_rad_s.data(), e.residual_rad_s.size());
  if (jacobians == nullptr) return true;
  if (!e.projected_jacobian.allFinite()) return false;
  e.projected_jacobian *= w;
  write_model_block_jacobians(e.projected_jacobian, q, params, inertia_k3_, jacobians);
  return true;
}

}  // namespace detail
}  // namespace magrec
