// The statistics of a fit at its solution, in two steps that the single-session fit (fit.cpp) and
// the joint fit (joint_fit.cpp) share: first the values (residuals, linear terms, Φ, σ, the
// projected Jacobian), then everything that follows from the covariance of the free parameters
// (σ's, correlations, the linear terms' covariance, warnings). The joint fit computes that
// covariance over all sessions at once between the two steps. Units: nT (device frame D), s since
// t1, parameters as parameters.hpp.
#pragma once

#include <Eigen/Core>
#include <array>
#include <vector>

#include "magrec/estimate/covariance.hpp"
#include "magrec/estimate/fit.hpp"
#include "projected_residual_cost.hpp"

namespace magrec::detail {

// What the first step leaves for the second (all 15 columns, free or not).
struct SolutionJacobian {
  // 3N x 15: P⊥ W^½ S ∂ĝ/∂x (the sign of ∂ĥ/∂x), or its reduce_rows() factor [R; 0] (16 x 15,
  // the same normal matrix) when the cache holds a single-session fit's reduced rows.
  Eigen::MatrixXd projected;
  Eigen::MatrixXd b_all;           // free linear terms x 15: their change per unit x is −B
  Eigen::MatrixXd inverse_normal;  // (X̃ᵀX̃)⁻¹ over the free linear terms
  std::vector<int> free_terms;     // indices of the estimated linear terms
  int rank = 0;                    // of the linear terms' design
};

// Step 1 at (q, x) (x in (λ, μ), not k3; `torque_axis` the fit's): t1, tN, N, state, parameters, value, free_indices,
// parameter_order, num_free, residuals, model, bias and linear terms' values, Φ, degrees of freedom
// and σ_nT; σ's NaN. `cache` is used when it holds this point. With `jacobian` non-null the model
// Jacobian is evaluated and projected into it. `shared_calibration` / `calibration_entries`: a
// calibration held in common with other sessions (joint fit), applied to the model before the
// elimination (`spec` then has no S of its own); the Jacobian then has its entries' columns after
// the 15 of the parameters, and result.calibration its mode and matrix (σ's left to the caller).
void evaluate_fit_values(const ForwardModel& model, const Eigen::Matrix3Xd& h, const Eigen::VectorXd& weights,
                         const std::array<bool, kNumFitParameters>& fixed, const LinearTermsSpec& spec, int torque_axis,
                         const Eigen::Vector4d& q, const Eigen::Matrix<double, kNumScalarBlocks, 1>& x,
                         EvaluationCache& cache, FitResult& result, SolutionJacobian* jacobian,
                         Calibration shared_calibration = Calibration::kNone,
                         const double* calibration_entries = nullptr);

// Step 2: `cov` is the analysis of the covariance of result.free_indices (in that order), followed
// by the shared calibration's entries when the Jacobian has their columns (they then enter the
// linear terms' covariance; the parameters' covariance and σ's are its first block), and `sigma2`
// the residual variance it was scaled with. Fills covariance, correlation, σ's, the
// linear terms' covariance and the warnings (undetermined and correlated parameters above
// `correlation_warning`, correlation_diagnosis.hpp; condition number above 10⁸).
void fill_fit_statistics(const CovarianceAnalysis& cov, double sigma2, const SolutionJacobian& jacobian,
                         const LinearTermsSpec& spec, double correlation_warning, FitResult& result);

}  // namespace magrec::detail
