// Bias elimination by per-component (weighted) mean removal; residuals in nT (device frame D),
// Jacobian rows 3n+i. See bias_projection.hpp.
#include "magrec/estimate/bias_projection.hpp"

#include "magrec/core/error.hpp"

namespace magrec {

Eigen::Vector3d project_out_bias(Eigen::Matrix3Xd& residual_nT, const Eigen::VectorXd* weights) {
  const Eigen::Index n = residual_nT.cols();
  if (n == 0) return Eigen::Vector3d::Zero();
  Eigen::Vector3d mean;
  if (weights == nullptr) {
    mean = residual_nT.rowwise().sum() / static_cast<double>(n);
  } else {
    if (weights->size() != n) throw NumericalError("project_out_bias: weights size differs from the sample count");
    mean = (residual_nT * (*weights)) / weights->sum();
  }
  residual_nT.colwise() -= mean;
  return mean;
}

Eigen::MatrixXd project_out_bias_jacobian(Eigen::Ref<Eigen::MatrixXd> jacobian, const Eigen::VectorXd* weights) {
  const Eigen::Index n = jacobian.rows() / 3;
  const Eigen::Index m = jacobian.cols();
  Eigen::MatrixXd mean = Eigen::MatrixXd::Zero(3, m);
  if (n == 0) return mean;
  if (weights != nullptr && weights->size() != n) {
    throw NumericalError("project_out_bias_jacobian: weights size differs from the sample count");
  }
  double total = 0.0;
  for (Eigen::Index k = 0; k < n; ++k) {
    const double w = weights ? (*weights)[k] : 1.0;
    mean += w * jacobian.middleRows(3 * k, 3);
    total += w;
  }
  mean /= total;
  for (Eigen::Index k = 0; k < n; ++k) jacobian.middleRows(3 * k, 3) -= mean;
  return mean;
}

}  // namespace magrec
