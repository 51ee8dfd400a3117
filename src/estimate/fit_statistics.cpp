// A fit's statistics at its solution: values and projected Jacobian (step 1), then σ's,
// correlations, the linear terms' covariance and the warnings from the parameters' covariance
// (step 2). Shared by fit() and joint_fit(); see fit_statistics.hpp. Units: nT (D), s since t1.
#include "fit_statistics.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>

#include "magrec/estimate/correlation_diagnosis.hpp"
#include "magrec/estimate/linear_terms.hpp"

namespace magrec::detail {

void evaluate_fit_values(const ForwardModel& model, const Eigen::Matrix3Xd& h, const Eigen::VectorXd& weights,
                         const std::array<bool, kNumFitParameters>& fixed, const LinearTermsSpec& spec, int torque_axis,
                         const Eigen::Vector4d& q, const Eigen::Matrix<double, kNumScalarBlocks, 1>& x,
                         EvaluationCache& cache, FitResult& result, SolutionJacobian* jacobian,
                         Calibration shared_calibration, const double* calibration_entries) {
  RotationalState state;
  ModelParameters params;
  to_state(q, x, torque_axis, state, params);
  Eigen::Matrix3Xd h_model;
  Eigen::MatrixXd jac;
  const bool want_jacobian = jacobian != nullptr;
  bool have_h = false, have_reduced = false;
  {
    std::lock_guard<std::mutex> lock(cache.mutex);
    if (const CachedEvaluation* hit = cache.find(q, x)) {
      h_model = hit->h;
      have_h = true;
      if (!hit->reduced) {
        jac = hit->jacobian;
      } else if (want_jacobian && hit->weights == weights) {
        // The reduced rows of a single-session fit at these weights: R and B as its cost had them.
        jacobian->projected = hit->reduced_jacobian;
        jacobian->b_all = hit->b_all;
        have_reduced = true;
      }
    }
  }
  const bool need_jacobian = want_jacobian && !have_reduced && jac.size() == 0;
  if (!have_h || need_jacobian) model.predict(state, params, h_model, need_jacobian ? &jac : nullptr);
  apply_shared_calibration(shared_calibration, calibration_entries, h_model, want_jacobian ? &jac : nullptr);
  const auto& times = model.times_s();
  const Eigen::Index n = h.cols();
  result.t1 = model.t1();
  result.tN = model.t1().plus_seconds(times.back());
  result.N = static_cast<int>(n);
  result.initial_state = state;
  result.parameters = params;
  const auto packed = pack_parameters(state, params);
  for (int j = 0; j < kNumFitParameters; ++j) {
    result.free[static_cast<std::size_t>(j)] = !fixed[static_cast<std::size_t>(j)];
    result.value[static_cast<std::size_t>(j)] = packed[j];
    result.sigma[static_cast<std::size_t>(j)] = std::numeric_limits<double>::quiet_NaN();
  }
  Eigen::Matrix3Xd e = h - h_model;
  const LinearTerms terms(spec, times, weights, h_model);
  const Eigen::VectorXd values = terms.eliminate(e);
  const Eigen::Matrix3d s_matrix = terms.calibration_matrix(values);
  const Eigen::Vector3d drift = terms.drift(values);
  result.bias_nT = terms.bias(values);
  if (spec.bias_only()) {
    result.h_model_nT = h_model;
  } else {
    result.h_model_nT = s_matrix * h_model + varying_bias_nT(spec, times, values);
  }
  result.residual_nT = e;
  result.weights = weights;
  double phi = 0.0;
  for (Eigen::Index k = 0; k < n; ++k) phi += weights[k] * e.col(k).squaredNorm();
  result.phi_nT2 = phi;

  result.free_indices.clear();
  result.parameter_order.clear();
  for (int j = 0; j < kNumFitParameters; ++j) {
    if (!fixed[static_cast<std::size_t>(j)]) {
      result.free_indices.push_back(j);
      result.parameter_order.push_back(fit_parameter_names()[static_cast<std::size_t>(j)]);
    }
  }
  const int m = static_cast<int>(result.free_indices.size());
  result.num_free = m;
  result.degrees_of_freedom = 3.0 * weights.sum() - m - terms.rank();
  const double sigma2 =
      result.degrees_of_freedom > 0.0 ? phi / result.degrees_of_freedom : std::numeric_limits<double>::quiet_NaN();
  result.sigma_nT = std::sqrt(sigma2);

  const double nan = std::numeric_limits<double>::quiet_NaN();
  CalibrationResult& cal = result.calibration;
  cal.mode = shared_calibration != Calibration::kNone ? shared_calibration : spec.calibration;
  cal.bias_drift = spec.bias_drift;
  cal.matrix = shared_calibration != Calibration::kNone
                   ? calibration_matrix_from_entries(shared_calibration, calibration_entries)
                   : s_matrix;
  cal.matrix_sigma = Eigen::Matrix3d::Constant(nan);
  cal.drift_nT_s = drift;
  cal.drift_sigma_nT_s = Eigen::Vector3d::Constant(nan);
  cal.regressors.clear();
  for (const BiasRegressor& r : spec.regressors) cal.regressors.emplace_back(r.name, r.unit);
  cal.terms = terms.names();
  cal.value = values;
  const int num_terms = terms.size();
  cal.held.assign(static_cast<std::size_t>(num_terms), true);
  for (int k : terms.free_terms()) cal.held[static_cast<std::size_t>(k)] = false;
  cal.sigma = Eigen::VectorXd::Constant(num_terms, nan);
  cal.covariance = Eigen::MatrixXd::Constant(num_terms, num_terms, nan);
  cal.correlation = Eigen::MatrixXd::Constant(num_terms, num_terms, nan);
  cal.covariance_with_parameters = Eigen::MatrixXd::Constant(num_terms, m, nan);
  cal.correlation_with_parameters = Eigen::MatrixXd::Constant(num_terms, m, nan);
  if (!want_jacobian) return;

  if (!have_reduced) {
    jacobian->projected = std::move(jac);
    jacobian->b_all = project_model_jacobian(terms, jacobian->projected, s_matrix, torque_axis);
  }
  jacobian->inverse_normal = terms.inverse_normal_matrix();
  jacobian->free_terms = terms.free_terms();
  jacobian->rank = terms.rank();
}

void fill_fit_statistics(const CovarianceAnalysis& cov, double sigma2, const SolutionJacobian& jacobian,
                         const LinearTermsSpec& spec, double correlation_warning, FitResult& result) {
  // The joint Gauss–Newton covariance of [x, c] from the stacked Jacobian [J̃, X̃] (J̃ = W^½ S ∂ĝ/∂x
  // at fixed c): its x block is σ² (J̃ᵀ P⊥ J̃)⁻¹, the covariance of the projected Jacobian, and
  // Cov c = σ² (X̃ᵀX̃)⁻¹ + B Cov_x Bᵀ, Cov(c, x) = −B Cov_x with B = X̃⁺ J̃ (docs/estimation.md).
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const int m = result.num_free;
  const auto all = static_cast<int>(cov.covariance.rows());  // m, or m + the shared calibration's entries
  CalibrationResult& cal = result.calibration;
  const auto num_linear = static_cast<Eigen::Index>(jacobian.free_terms.size());
  Eigen::MatrixXd b_f(num_linear, all);
  for (int c = 0; c < m; ++c) b_f.col(c) = jacobian.b_all.col(result.free_indices[static_cast<std::size_t>(c)]);
  for (int c = m; c < all; ++c) b_f.col(c) = jacobian.b_all.col(kNumFitParameters + c - m);
  result.covariance = cov.covariance.topLeftCorner(m, m);
  result.correlation = cov.correlation.topLeftCorner(m, m);
  result.singular_values = cov.singular_values;
  result.condition_number = cov.condition_number;
  for (int c = 0; c < m; ++c) {
    result.sigma[static_cast<std::size_t>(result.free_indices[static_cast<std::size_t>(c)])] = cov.sigma[c];
  }
  const Eigen::MatrixXd cov_cc = sigma2 * jacobian.inverse_normal + b_f * cov.covariance * b_f.transpose();
  const Eigen::MatrixXd cov_cx = -b_f * cov.covariance;
  const auto& free_terms = jacobian.free_terms;
  for (Eigen::Index a = 0; a < num_linear; ++a) {
    const auto ka = free_terms[static_cast<std::size_t>(a)];
    cal.sigma[ka] = std::sqrt(std::max(cov_cc(a, a), 0.0));
    if (std::isnan(cov_cc(a, a))) cal.sigma[ka] = nan;
    for (Eigen::Index b = 0; b < num_linear; ++b) {
      const auto kb = free_terms[static_cast<std::size_t>(b)];
      cal.covariance(ka, kb) = cov_cc(a, b);
      cal.correlation(ka, kb) = a == b ? 1.0 : cov_cc(a, b) / std::sqrt(cov_cc(a, a) * cov_cc(b, b));
    }
    for (int c = 0; c < m; ++c) {
      cal.covariance_with_parameters(ka, c) = cov_cx(a, c);
      cal.correlation_with_parameters(ka, c) = cov_cx(a, c) / std::sqrt(cov_cc(a, a) * cov.covariance(c, c));
    }
  }
  const auto bias_index = static_cast<Eigen::Index>(num_calibration_terms(spec.calibration));
  for (int i = 0; i < 3; ++i) result.bias_sigma_nT[i] = cal.sigma[bias_index + i];
  if (bias_index > 0) cal.matrix_sigma = calibration_sigma_matrix(spec.calibration, cal.sigma.head(bias_index));
  if (spec.bias_drift)
    for (int i = 0; i < 3; ++i) cal.drift_sigma_nT_s[i] = cal.sigma[bias_index + 3 + i];
  if (jacobian.rank < static_cast<int>(num_linear)) {
    result.warnings.push_back(
        fmt::format("the linear terms (calibration, bias, drift) are not all determined by the "
                    "data (rank {} of {})",
                    jacobian.rank, num_linear));
  }
  // Strong correlations of the calibration, drift and regressor terms (the bias's are those of the
  // seed).
  for (Eigen::Index a = 0; a < num_linear; ++a) {
    const auto ka = free_terms[static_cast<std::size_t>(a)];
    const std::string& name = cal.terms[static_cast<std::size_t>(ka)];
    if (ka >= bias_index && ka < bias_index + 3) continue;
    for (int c = 0; c < m; ++c) {
      const double r = cal.correlation_with_parameters(ka, c);
      if (std::isfinite(r) && std::abs(r) > correlation_warning)
        result.warnings.push_back(fmt::format("strong correlation {:.4f} between '{}' and '{}'", r, name,
                                              result.parameter_order[static_cast<std::size_t>(c)]));
    }
    for (Eigen::Index b = a + 1; b < num_linear; ++b) {
      const auto kb = free_terms[static_cast<std::size_t>(b)];
      const double r = cal.correlation(ka, kb);
      if (std::isfinite(r) && std::abs(r) > correlation_warning)
        result.warnings.push_back(fmt::format("strong correlation {:.4f} between '{}' and '{}'", r, name,
                                              cal.terms[static_cast<std::size_t>(kb)]));
    }
  }

  // Undetermined and correlated parameters: one sentence per cause (correlation_diagnosis.hpp).
  for (const std::string& sentence : diagnose_correlations(result, correlation_warning).sentences)
    result.warnings.push_back(sentence);
  if (std::isfinite(cov.condition_number) && cov.condition_number > 1e8 && cov.undetermined.empty()) {
    result.warnings.push_back(fmt::format("ill-conditioned problem: condition number {:.3g}", cov.condition_number));
  }
}

}  // namespace magrec::detail
