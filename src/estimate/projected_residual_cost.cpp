// Weighted residuals with the linear terms eliminated, and their Jacobian, for Ceres (nT, device
// frame D); see projected_residual_cost.hpp.
#include "projected_residual_cost.hpp"

#include <Eigen/QR>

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

Eigen::MatrixXd reduce_rows(Eigen::MatrixXd& projected, const Eigen::VectorXd* residual,
                            Eigen::VectorXd* reduced_residual) {
  const Eigen::Index p = projected.cols();
  if (projected.rows() <= p) throw NumericalError("reduce_rows: no more rows than columns");
  const Eigen::HouseholderQR<Eigen::Ref<Eigen::MatrixXd>> qr(projected);
  Eigen::MatrixXd out = Eigen::MatrixXd::Zero(p + 1, p);
  out.topRows(p) = qr.matrixQR().topRows(p).triangularView<Eigen::Upper>();
  if (residual != nullptr) {
    const Eigen::VectorXd qt_r = qr.householderQ().adjoint() * (*residual);
    reduced_residual->resize(p + 1);
    reduced_residual->head(p) = qt_r.head(p);
    (*reduced_residual)[p] = qt_r.tail(qt_r.size() - p).norm();
  }
  return out;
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
  if (reduced_rows_) return evaluate_reduced(q, x, state, params, residuals, jacobians);

  // Ceres evaluates a trial point without the Jacobian and, when it accepts the step, asks again
  // with it: computing the Jacobian always (and caching it) saves the second integration.
  Eigen::Matrix3Xd h_model;
  Eigen::MatrixXd jac;
  bool cached = false;
  {
    std::lock_guard<std::mutex> lock(cache_.mutex);
    if (const CachedEvaluation* hit = cache_.find(q, x); hit != nullptr && !hit->reduced) {
      h_model = hit->h;
      if (jacobians != nullptr) jac = hit->jacobian;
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
      CachedEvaluation entry;
      entry.q = q;
      entry.x = x;
      entry.h = h_model;
      entry.jacobian = jac;
      std::lock_guard<std::mutex> lock(cache_.mutex);
      cache_.store(std::move(entry));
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
    if (!e.allFinite()) return false;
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
  if (!jac.allFinite()) return false;
  const Eigen::Index n = e.cols();
  write_model_block_jacobians(jac, q, params, inertia_k3_, jacobians);
  if (shared_calibration_ != Calibration::kNone && jacobians[1 + kNumScalarBlocks] != nullptr) {
    const int num_s = num_calibration_terms(shared_calibration_);
    Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(
        jacobians[1 + kNumScalarBlocks], 3 * n, num_s) = -jac.rightCols(num_s);
  }
  return true;
}

// The reduced rows: one integration with the Jacobian at each new point (a trial point's is
// cached for Ceres' second call, with the Jacobian, once it accepts the step).
bool ProjectedResidualCost::evaluate_reduced(const Eigen::Vector4d& q,
                                             const Eigen::Matrix<double, kNumScalarBlocks, 1>& x,
                                             const RotationalState& state, const ModelParameters& params,
                                             double* residuals, double** jacobians) const {
  Eigen::VectorXd reduced_residual;
  Eigen::MatrixXd reduced_jacobian;
  bool cached = false;
  {
    std::lock_guard<std::mutex> lock(cache_.mutex);
    if (const CachedEvaluation* hit = cache_.find(q, x); hit != nullptr && hit->reduced && hit->weights == weights_) {
      reduced_residual = hit->reduced_residual;
      reduced_jacobian = hit->reduced_jacobian;
      cached = true;
    }
  }
  if (!cached) {
    Eigen::Matrix3Xd h_model;
    Eigen::MatrixXd b_all;
    if (linear_.bias_only() && static_cast<std::size_t>(h_.cols()) > stream_block_samples_) {
      if (!stream_reduced_rows(state, params, h_model, reduced_residual, reduced_jacobian, b_all)) return false;
    } else {
      Eigen::MatrixXd jac;
      try {
        model_.predict(state, params, h_model, &jac);
      } catch (const NumericalError&) {
        return false;
      }
      if (!h_model.allFinite() || !jac.allFinite()) return false;
      Eigen::Matrix3Xd e = h_ - h_model;
      const Eigen::Index n = e.cols();
      try {
        const LinearTerms terms(linear_, model_.times_s(), weights_, h_model);
        const Eigen::VectorXd values = terms.eliminate(e);
        b_all = project_model_jacobian(terms, jac, terms.calibration_matrix(values), torque_axis_);
      } catch (const NumericalError&) {
        return false;
      }
      Eigen::VectorXd r(3 * n);
      for (Eigen::Index k = 0; k < n; ++k) r.segment<3>(3 * k) = sqrt_w_[k] * e.col(k);
      reduced_jacobian = reduce_rows(jac, &r, &reduced_residual);
    }
    // Finite model values can still overflow in the elimination or the QR (a trial point with a
    // huge dipole: Jacobian entries ~1e200); Ceres would reject the step too, but with a log dump.
    if (!reduced_residual.allFinite() || !reduced_jacobian.allFinite()) return false;
    CachedEvaluation entry;
    entry.q = q;
    entry.x = x;
    entry.h = std::move(h_model);
    entry.reduced = true;
    entry.weights = weights_;
    entry.reduced_residual = reduced_residual;
    entry.reduced_jacobian = reduced_jacobian;
    entry.b_all = std::move(b_all);
    std::lock_guard<std::mutex> lock(cache_.mutex);
    cache_.store(std::move(entry));
  }
  Eigen::Map<Eigen::VectorXd>(residuals, reduced_residual.size()) = reduced_residual;
  if (jacobians != nullptr) write_model_block_jacobians(reduced_jacobian, q, params, inertia_k3_, jacobians);
  return true;
}

// The bias-only reduced rows without the whole Jacobian: Householder QR of
// [X̃ | W^½ J | ỹ] (X̃ = W^½ [I₃; I₃; …], the bias's design; J = ∂ĥ/∂x; ỹ = W^½ (h − ĥ)), one block
// of samples at a time, the 19 x 19 triangle of the rows so far stacked on the next block. In the
// final triangle [[R_xx, R_xj, r_x], [0, R_jj, r_j], [0, 0, ρ]], R_jj is the triangular factor of
// the bias-projected P⊥ W^½ J, and (r_j, |ρ|) the projected residual in its basis: reduce_rows()'s
// result for the materialised Jacobian. R_xx⁻¹ R_xj is the weighted mean of J (B).
bool ProjectedResidualCost::stream_reduced_rows(const RotationalState& state, const ModelParameters& params,
                                                Eigen::Matrix3Xd& h_model, Eigen::VectorXd& reduced_residual,
                                                Eigen::MatrixXd& reduced_jacobian, Eigen::MatrixXd& b_all) const {
  constexpr int p = kNumFitParameters, columns = 3 + p + 1;
  Eigen::MatrixXd triangle(0, columns), stack;
  try {
    model_.predict_in_blocks(
        state, params, h_model, stream_block_samples_,
        [&](std::size_t first, const Eigen::Ref<const Eigen::MatrixXd>& rows) {
          const Eigen::Index samples = rows.rows() / 3, top = triangle.rows();
          stack.resize(top + 3 * samples, columns);
          stack.topRows(top) = triangle;
          for (Eigen::Index k = 0; k < samples; ++k) {
            const Eigen::Index n = static_cast<Eigen::Index>(first) + k;
            const double sw = sqrt_w_[n];
            auto out = stack.middleRows<3>(top + 3 * k);
            out.leftCols<3>() = sw * Eigen::Matrix3d::Identity();
            out.middleCols<p>(3) = sw * rows.middleRows<3>(3 * k);
            out.col(columns - 1) = sw * (h_.col(n) - h_model.col(n));
          }
          const Eigen::HouseholderQR<Eigen::Ref<Eigen::MatrixXd>> qr(stack);
          triangle =
              qr.matrixQR().topRows(std::min<Eigen::Index>(stack.rows(), columns)).triangularView<Eigen::Upper>();
        });
  } catch (const NumericalError&) {
    return false;
  }
  if (triangle.rows() < columns || !triangle.allFinite() || !h_model.allFinite()) return false;
  reduced_jacobian = Eigen::MatrixXd::Zero(p + 1, p);
  reduced_jacobian.topRows(p) = triangle.block(3, 3, p, p);
  reduced_residual.resize(p + 1);
  reduced_residual.head(p) = triangle.block(3, columns - 1, p, 1);
  reduced_residual[p] = std::abs(triangle(columns - 1, columns - 1));
  b_all = triangle.topLeftCorner<3, 3>().triangularView<Eigen::Upper>().solve(triangle.block(0, 3, 3, p));
  return true;
}

}  // namespace magrec::detail
