// Covariance, correlation, condition number and rank analysis of a least-squares Jacobian
// (column-scaled QR + SVD). Units: those of the Jacobian's columns (see covariance.hpp).
#include "magrec/estimate/covariance.hpp"

#include <Eigen/QR>
#include <Eigen/SVD>
#include <cmath>
#include <limits>

namespace magrec {

CovarianceAnalysis analyse_covariance(const Eigen::MatrixXd& jacobian, double sigma2, double relative_tolerance) {
  const Eigen::Index m = jacobian.cols();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  CovarianceAnalysis out;
  out.covariance = Eigen::MatrixXd::Constant(m, m, nan);
  out.correlation = Eigen::MatrixXd::Constant(m, m, nan);
  out.sigma = Eigen::VectorXd::Constant(m, nan);
  out.singular_values = Eigen::VectorXd::Zero(m);
  if (m == 0) {
    out.condition_number = 1.0;
    return out;
  }

  Eigen::VectorXd scale = jacobian.colwise().norm().transpose();
  Eigen::MatrixXd scaled = jacobian;
  for (Eigen::Index j = 0; j < m; ++j) {
    if (scale[j] > 0.0 && std::isfinite(scale[j])) scaled.col(j) /= scale[j];
    else scaled.col(j).setZero();
  }
  Eigen::MatrixXd r;
  if (scaled.rows() >= m) {
    Eigen::HouseholderQR<Eigen::MatrixXd> qr(scaled);
    r = qr.matrixQR().topRows(m).triangularView<Eigen::Upper>();
  } else {
    r = scaled;
  }
  // One-sided Jacobi for a single session's ≤ 14 columns (accurate, and the figures of every fit
  // so far); divide and conquer for the hundreds of a joint fit, where Jacobi's sweeps dominated
  // its statistics (0.1 s at 185 columns, measured).
  Eigen::VectorXd s;
  Eigen::MatrixXd v;
  if (m <= 32) {
    const Eigen::JacobiSVD<Eigen::MatrixXd> svd(r, Eigen::ComputeFullV);
    s = svd.singularValues();
    v = svd.matrixV();
  } else {
    const Eigen::BDCSVD<Eigen::MatrixXd> svd(r, Eigen::ComputeFullV);
    s = svd.singularValues();
    v = svd.matrixV();
  }
  out.singular_values.head(s.size()) = s;
  const double s_max = s.size() > 0 ? s[0] : 0.0;
  const double s_min = s.size() == m ? s[m - 1] : 0.0;
  out.condition_number = s_min > 0.0 ? s_max / s_min : std::numeric_limits<double>::infinity();

  Eigen::MatrixXd cov_scaled = Eigen::MatrixXd::Zero(m, m);
  Eigen::VectorXd null_loading = Eigen::VectorXd::Zero(m);
  int rank = 0;
  for (Eigen::Index i = 0; i < m; ++i) {
    const double si = i < s.size() ? s[i] : 0.0;
    if (si > relative_tolerance * s_max && si > 0.0) {
      cov_scaled += v.col(i) * v.col(i).transpose() / (si * si);
      ++rank;
    } else {
      null_loading += v.col(i).cwiseAbs2();
    }
  }
  out.rank = rank;
  std::vector<bool> bad(static_cast<std::size_t>(m), false);
  for (Eigen::Index j = 0; j < m; ++j) {
    if (!(scale[j] > 0.0) || !std::isfinite(scale[j]) || null_loading[j] > 0.01) {
      bad[static_cast<std::size_t>(j)] = true;
      out.undetermined.push_back(static_cast<int>(j));
    }
  }
  for (Eigen::Index i = 0; i < m; ++i) {
    if (bad[static_cast<std::size_t>(i)]) continue;
    for (Eigen::Index j = 0; j < m; ++j) {
      if (bad[static_cast<std::size_t>(j)]) continue;
      out.covariance(i, j) = sigma2 * cov_scaled(i, j) / (scale[i] * scale[j]);
    }
  }
  for (Eigen::Index i = 0; i < m; ++i) {
    if (!bad[static_cast<std::size_t>(i)]) out.sigma[i] = std::sqrt(std::max(out.covariance(i, i), 0.0));
  }
  for (Eigen::Index i = 0; i < m; ++i) {
    for (Eigen::Index j = 0; j < m; ++j) {
      if (bad[static_cast<std::size_t>(i)] || bad[static_cast<std::size_t>(j)]) continue;
      const double d = std::sqrt(cov_scaled(i, i) * cov_scaled(j, j));
      out.correlation(i, j) = i == j ? 1.0 : (d > 0.0 ? cov_scaled(i, j) / d : 0.0);
    }
  }
  return out;
}

}  // namespace magrec
