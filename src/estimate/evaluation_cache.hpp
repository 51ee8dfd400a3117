// EvaluationCache: a session model's last two evaluations inside a fit, so that neither Ceres'
// second call at an accepted point nor the solution's statistics integrate again.
//
// Ceres evaluates a trial point without the Jacobian and asks again, with it, when it accepts the
// step; the costs compute the Jacobian at every point and keep it here. Ceres ends at its last
// accepted point, while its last evaluation is often a trial point after it (rejected, or one
// whose decrease is within the function tolerance): with one entry the statistics would find the
// trial point and integrate once more. A full 3N x 15 Jacobian is kept in one entry only.
#pragma once

#include <Eigen/Core>
#include <array>
#include <mutex>

#include "magrec/estimate/parameters.hpp"

namespace magrec::detail {

constexpr int kNumScalarBlocks = kNumFitParameters - 3;  // ω1..β (ε included), one Ceres block each

// One evaluation at (q, x): ĥ and either the model's Jacobian ∂ĝ/∂x (3N x 15) or, from a cost
// with reduced rows at the weights `weights`, its reduced residual and projected Jacobian
// (reduce_rows()) and B (LinearTerms::project_jacobian).
struct CachedEvaluation {
  Eigen::Vector4d q = Eigen::Vector4d::Zero();
  Eigen::Matrix<double, kNumScalarBlocks, 1> x = Eigen::Matrix<double, kNumScalarBlocks, 1>::Zero();
  Eigen::Matrix3Xd h;
  Eigen::MatrixXd jacobian;  // empty when `reduced`
  bool reduced = false;
  Eigen::VectorXd weights;
  Eigen::VectorXd reduced_residual;
  Eigen::MatrixXd reduced_jacobian;
  Eigen::MatrixXd b_all;
};

class EvaluationCache {
 public:
  std::mutex mutex;  // held around find() and store() and while an entry found is read

  // The entry at exactly (q, x), or nullptr.
  const CachedEvaluation* find(const Eigen::Vector4d& q, const Eigen::Matrix<double, kNumScalarBlocks, 1>& x) const;
  // The entry stored last, or nullptr.
  const CachedEvaluation* newest() const;
  // Keeps `entry` in place of the older entry (and drops the other's full Jacobian if `entry`
  // has one, so that memory stays at one 3N x 15 matrix).
  void store(CachedEvaluation entry);

 private:
  std::array<CachedEvaluation, 2> entries_;
  std::array<bool, 2> valid_{};
  int newest_ = 1;
};

}  // namespace magrec::detail
