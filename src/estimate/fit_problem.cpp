// One session's residual block in a Ceres problem (manifold, constant blocks, inertia bounds) and
// the local fit's solver settings, shared by fit() and joint_fit(); see fit_problem.hpp.
#include "fit_problem.hpp"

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
