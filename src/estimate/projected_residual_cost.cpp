// Weighted residuals with the linear terms eliminated, and their Jacobian, for Ceres (nT, device
// frame D); see projected_residual_cost.hpp.
#include "projected_residual_cost.hpp"

#include "attitude_manifold.hpp"
#include "magrec/core/error.hpp"

namespace magrec::detail {

void apply_shared_calibration(Calibration c, const double* entries, Eigen::Matrix3Xd& g_nT, Eigen::MatrixXd* jacobian) {
  if (c == Calibration::kNone) return;
  const Eigen::Matrix3d s = calibration_matrix_from_entries(c, entries);
  if (jacobian != nullptr) {
    const Eigen::MatrixXd ds = calibration_entry_jacobian(c, g_nT);
    const Eigen::Index model_columns = jacobian->cols();
    jacobian->conservativeResize(Eigen::NoChange, model_columns + ds.cols());
    for (Eigen::Index t = 0; t < g_nT.cols(); ++t)
      jacobian->block(3 * t, 0, 3, model_columns) = s * jacobian->block(3 * t, 0, 3, model_columns);
    jacobian->rightCols(ds.cols()) = ds;
  }
  g_nT = s * g_nT;
}

bool read_model_blocks(double const* const* parameters, bool inertia_k3, int torque_axis, Eigen::Vector4d& q,
                       Eigen::Matrix<double, kNumScalarBlocks, 1>& x, RotationalState& state, ModelParameters& params) {
  q = Eigen::Vector4d(parameters[0][0], parameters[0][1], parameters[0][2], parameters[0][3]);
  for (int b = 0; b < kNumScalarBlocks; ++b) x[b] = parameters[1 + b][0];
  constexpr int kLambdaSlot = kLambda - 3, kMuSlot = kMu - 3;
  if (inertia_k3) x[kLambdaSlot] = lambda_from_k3(x[kLambdaSlot], x[kMuSlot]);
  to_state(q, x, torque_axis, state, params);
  return inertia_ratios_physical(params.lambda, params.mu) && x.allFinite() && q.allFinite();
}

void write_model_block_jacobians(Eigen::MatrixXd& model_jacobian, const Eigen::Vector4d& q,
                                 const ModelParameters& params, bool inertia_k3, double** jacobians) {
  if (inertia_k3) {
    // λ = (1 + k3)/(1 − μ): ∂λ/∂k3 = 1/(1 − μ), ∂λ/∂μ at fixed k3 = λ/(1 − μ).
    const double one_minus_mu = 1.0 - params.mu;
    model_jacobian.col(kMu) += model_jacobian.col(kLambda) * (params.lambda / one_minus_mu);
    model_jacobian.col(kLambda) /= one_minus_mu;
  }
  const Eigen::Index rows = model_jacobian.rows();
  if (jacobians[0] != nullptr) ambient_from_tangent(-model_jacobian.leftCols<3>(), q, jacobians[0]);
  for (int b = 0; b < kNumScalarBlocks; ++b) {
    if (jacobians[1 + b] == nullptr) continue;
    Eigen::Map<Eigen::VectorXd>(jacobians[1 + b], rows) = -model_jacobian.col(3 + b);
  }
}

bool ProjectedResidualCost::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  Eigen::Vector4d q;
  Eigen::Matrix<double, kNumScalarBlocks, 1> x;
  RotationalState state;
  ModelParameters params;
  if (!read_model_blocks(parameters, inertia_k3_, torque_axis_, q, x, state, params)) return false;

  // Ceres evaluates a trial point without the Jacobian and, when it accepts the step, asks again
  // with it: computing the Jacobian always (and caching it) saves the second integration.
  Eigen::Matrix3Xd h_model;
  Eigen::MatrixXd jac;
  bool cached = false;
  {
    std::lock_guard<std::mutex> lock(cache_.mutex);
    if (cache_.valid && cache_.q == q && cache_.x == x) {
      h_model = cache_.h;
      if (jacobians != nullptr) jac = cache_.jacobian;
      cached = true;
    }
  }
  if (!cached) {
    try {
      model_.predict(state, params, h_model, always_jacobian_ || jacobians != nullptr ? &jac : nullptr);
    } catch (const NumericalError&) {
      return false;
    }
    if (!h_model.allFinite() || (jac.size() > 0 && !jac.allFinite())) return false;
    if (jac.size() > 0) {
      std::lock_guard<std::mutex> lock(cache_.mutex);
      cache_.valid = true;
      cache_.q = q;
      cache_.x = x;
      cache_.h = h_model;
      cache_.jacobian = jac;
    }
  }
  if (shared_calibration_ != Calibration::kNone)
    apply_shared_calibration(shared_calibration_, parameters[1 + kNumScalarBlocks], h_model,
                             jacobians != nullptr ? &jac : nullptr);
  Eigen::Matrix3Xd e = h_ - h_model;
  Eigen::VectorXd values;
  try {
    const LinearTerms terms(linear_, model_.times_s(), weights_, h_model);
    values = terms.eliminate(e);
    const Eigen::Index n = e.cols();
    for (Eigen::Index k = 0; k < n; ++k) {
      for (int i = 0; i < 3; ++i) residuals[3 * k + i] = sqrt_w_[k] * e(i, k);
    }
    if (jacobians == nullptr) return true;
    // ∂r/∂x = −P⊥ W^½ S ∂ĝ/∂x (Kaufman); with only the bias eliminated this is exact.
    project_model_jacobian(terms, jac, terms.calibration_matrix(values), torque_axis_);
  } catch (const NumericalError&) {
    return false;
  }
  const Eigen::Index n = e.cols();
  write_model_block_jacobians(jac, q, params, inertia_k3_, jacobians);
  if (shared_calibration_ != Calibration::kNone && jacobians[1 + kNumScalarBlocks] != nullptr) {
    const int num_s = num_calibration_terms(shared_calibration_);
    Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
        jacobians[1 + kNumScalarBlocks], 3 * n, num_s) = -jac.rightCols(num_s);
  }
  return true;
}

}  // namespace magrec::detail
