// Formal errors of a least-squares fit: covariance σ² (JᵀJ)⁻¹ with rank-deficiency detection.
//
// J is the Jacobian of the (bias-projected) residuals at the minimum restricted to the free
// parameters (3N x m, any units per column). Columns are scaled to unit norm (so the result does
// not depend on the units of each parameter), the scaled matrix is reduced by Householder QR and
// its m x m triangle decomposed by SVD. Singular values below `relative_tolerance` times the
// largest mark directions the data do not determine: parameters loading on them (|v_j|² > 1 %)
// are reported as undetermined and their rows/columns of the covariance are NaN; the others get
// the pseudo-inverse covariance. The condition number is that of the column-scaled Jacobian.
#pragma once

#include <Eigen/Core>
#include <vector>

namespace magrec {

struct CovarianceAnalysis {
  Eigen::MatrixXd covariance;       // m x m, in the units of J's columns squared times σ²'s
  Eigen::MatrixXd correlation;      // m x m, 1 on the diagonal, NaN for undetermined parameters
  Eigen::VectorXd sigma;            // sqrt of the diagonal
  Eigen::VectorXd singular_values;  // of the column-scaled J, descending
  double condition_number = 0.0;    // largest / smallest singular value (inf if singular)
  std::vector<int> undetermined;    // column indices (0..m-1) the data do not determine
  int rank = 0;
};

// `sigma2` is the residual variance σ² [nT²]; `relative_tolerance` on the scaled singular values.
CovarianceAnalysis analyse_covariance(const Eigen::MatrixXd& jacobian, double sigma2, double relative_tolerance = 1e-9);

}  // namespace magrec
