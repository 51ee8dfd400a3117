// The gyro's residual block of a fit with --use-gyro (magrec/estimate/gyro_fusion.hpp): the rates
// measured less the model's A ω_B, the gyro bias eliminated, weighed into nT by σ_m/σ_g.
//
// Parameter blocks: as ProjectedResidualCost's, [0] the attitude quaternion, then ω1..β.
// Residual r_{3m+i} = w (P(ω_g − ω̂))_i [nT], w = σ_m/σ_g [nT per rad/s] read at each evaluation,
// P removing the per-axis mean over the gyro samples (exact: the bias is constant and linear).
#pragma once

#include <ceres/cost_function.h>
#include <Eigen/Core>

#include "magrec/estimate/gyro_fusion.hpp"
#include "projected_residual_cost.hpp"

namespace magrec::detail {

// The gyro residuals at a state and parameters, the bias eliminated.
struct GyroEvaluation {
  Eigen::Matrix3Xd residual_rad_s;     // P(ω_g − ω̂), device frame
  Eigen::Vector3d bias_rad_s;          // mean(ω_g − ω̂): the least-squares gyro bias
  Eigen::MatrixXd projected_jacobian;  // P ∂ω̂/∂x, 3M x 15 (empty unless asked for)
  Eigen::MatrixXd mean_jacobian;       // the per-axis mean rows of ∂ω̂/∂x, 3 x 15 (likewise)
};
GyroEvaluation evaluate_gyro(const GyroData& gyro, const RotationalState& state, const ModelParameters& params,
                             bool with_jacobian);
// √(Σ |P e|² / (3M − 3)) [rad/s]: the gyro's residual σ per axis.
double gyro_residual_sigma(const GyroEvaluation& e);

class GyroResidualCost final : public ceres::CostFunction {
 public:
  GyroResidualCost(const GyroData& gyro, const double* weight_nT_per_rad_s, bool inertia_k3, int torque_axis);
  bool Evaluate(double const* const* parameters, double* residuals, double** jacobians) const override;

 private:
  const GyroData& gyro_;
  const double* weight_;
  bool inertia_k3_;
  int torque_axis_;
};

}  // namespace magrec::detail
