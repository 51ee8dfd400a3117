// One session's residual block in a Ceres problem (manifold, constant blocks, inertia bounds) and
// the local fit's solver settings, shared by fit() and joint_fit(); see fit_problem.hpp.
#include "fit_problem.hpp"

#include <algorithm>
#include <vector>

#include "attitude_manifold.hpp"

namespace magrec::detail {

void add_session_residual_block(ceres::Problem& problem, ceres::CostFunction* cost, double* q, const ScalarBlocks& x,
                                const std::array<bool, kNumFitParameters>& fixed, bool inertia_k3,
                                double* calibration_block) {
  std::vector<double*> blocks;
  blocks.push_back(q);
  blocks.insert(blocks.end(), x.begin(), x.end());
  if (calibration_block != nullptr) blocks.push_back(calibration_block);
  problem.AddResidualBlock(cost, nullptr, blocks);
  problem.SetManifold(q, new BodyRotationManifold());
  if (fixed[kTheta1]) problem.SetParameterBlockConstant(q);
  for (int b = 0; b < kNumScalarBlocks; ++b) {
    if (fixed[static_cast<std::size_t>(3 + b)]) problem.SetParameterBlockConstant(x[static_cast<std::size_t>(b)]);
  }
  double* lambda = x[kLambda - 3];
  double* mu = x[kMu - 3];
  if (inertia_k3) {
    // The box of the physical domain, less the degenerate edges λ = 0 (k3 = −1) and λ = ∞ (μ = 1).
    problem.SetParameterLowerBound(lambda, 0, -1.0 + 1e-6);
    problem.SetParameterUpperBound(lambda, 0, 1.0);
    problem.SetParameterLowerBound(mu, 0, -1.0);
    problem.SetParameterUpperBound(mu, 0, 1.0 - 1e-6);
  } else {
    if (!fixed[kLambda]) problem.SetParameterLowerBound(lambda, 0, 1e-3);
    if (!fixed[kMu]) {
      problem.SetParameterLowerBound(mu, 0, -1.0);
      problem.SetParameterUpperBound(mu, 0, 1.0);
    }
  }
}

PriorCost::PriorCost(std::vector<ParameterPrior> priors, bool inertia_k3, const double* noise_nT)
    : priors_(std::move(priors)), inertia_k3_(inertia_k3), noise_nT_(noise_nT) {
  int rows = 0;
  for (const ParameterPrior& p : priors_) {
    rows += static_cast<int>(p.indices.size());
    for (int index : p.indices) {
      slots_.push_back(index);
      if (inertia_k3_ && (index == kLambda || index == kMu)) slots_.push_back(index == kLambda ? kMu : kLambda);
    }
  }
  std::sort(slots_.begin(), slots_.end());
  slots_.erase(std::unique(slots_.begin(), slots_.end()), slots_.end());
  set_num_residuals(rows);
  for (std::size_t i = 0; i < slots_.size(); ++i) mutable_parameter_block_sizes()->push_back(1);
}

bool PriorCost::Evaluate(double const* const* parameters, double* residuals, double** jacobians) const {
  Eigen::Matrix<double, kNumFitParameters, 1> x_all = Eigen::Matrix<double, kNumFitParameters, 1>::Zero();
  for (std::size_t i = 0; i < slots_.size(); ++i) x_all[slots_[i]] = parameters[i][0];
  // With k3 in the λ slot: λ = (1 + k3)/(1 − μ), ∂λ/∂k3 = 1/(1 − μ), ∂λ/∂μ = λ/(1 − μ).
  double dlambda_dk3 = 1.0, dlambda_dmu = 0.0;
  const bool k3 = inertia_k3_ && std::find(slots_.begin(), slots_.end(), kLambda) != slots_.end();
  if (k3) {
    const double one_minus_mu = 1.0 - x_all[kMu];
    x_all[kLambda] = lambda_from_k3(x_all[kLambda], x_all[kMu]);
    dlambda_dk3 = 1.0 / one_minus_mu;
    dlambda_dmu = x_all[kLambda] / one_minus_mu;
  }
  const PriorRows rows = prior_rows(priors_, x_all);
  const double noise = *noise_nT_;
  const auto n = rows.residual.size();
  Eigen::Map<Eigen::VectorXd>(residuals, n) = noise * rows.residual;
  if (jacobians == nullptr) return true;
  for (std::size_t i = 0; i < slots_.size(); ++i) {
    if (jacobians[i] == nullptr) continue;
    Eigen::Map<Eigen::VectorXd> column(jacobians[i], n);
    const int slot = slots_[i];
    if (k3 && slot == kLambda) column = noise * dlambda_dk3 * rows.jacobian.col(kLambda);
    else if (k3 && slot == kMu) column = noise * (rows.jacobian.col(kMu) + dlambda_dmu * rows.jacobian.col(kLambda));
    else column = noise * rows.jacobian.col(slot);
  }
  return true;
}

void add_prior_block(ceres::Problem& problem, const std::vector<ParameterPrior>& priors, const ScalarBlocks& x,
                     bool inertia_k3, const double* noise_nT) {
  if (priors.empty()) return;
  auto* cost = new PriorCost(priors, inertia_k3, noise_nT);
  std::vector<double*> blocks;
  for (int slot : cost->slots()) blocks.push_back(x[static_cast<std::size_t>(slot - 3)]);
  problem.AddResidualBlock(cost, nullptr, blocks);
}

ceres::Solver::Options local_fit_solver_options(const FitOptions& options, ceres::LinearSolverType linear_solver) {
  ceres::Solver::Options solver_options;
  solver_options.minimizer_type = ceres::TRUST_REGION;
  solver_options.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  solver_options.linear_solver_type = linear_solver;
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.function_tolerance = options.function_tolerance;
  solver_options.parameter_tolerance = options.parameter_tolerance;
  solver_options.gradient_tolerance = options.gradient_tolerance;
  solver_options.max_num_consecutive_invalid_steps = 20;
  // With bounds Ceres would otherwise run a projected line search that evaluates the Jacobian at
  // every trial point; the projected trust-region step is enough here.
  solver_options.max_num_line_search_step_size_iterations = 0;
  solver_options.num_threads = 1;
  solver_options.logging_type = options.solver_progress_to_stdout ? ceres::PER_MINIMIZER_ITERATION : ceres::SILENT;
  solver_options.minimizer_progress_to_stdout = options.solver_progress_to_stdout;
  return solver_options;
}

}  // namespace magrec::detail
