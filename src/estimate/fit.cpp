// The local fit: Ceres Levenberg–Marquardt on the bias-projected residuals with the model's
// analytic Jacobian, optional IRLS robust loss, and the formal errors at the minimum.
// Units: nT (device frame D), s since t1, parameters as in parameters.hpp.
#include "magrec/estimate/fit.hpp"
#include "magrec/estimate/correlation_diagnosis.hpp"

#include <ceres/ceres.h>
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <mutex>

#include "attitude_manifold.hpp"
#include "magrec/core/error.hpp"
#include "magrec/estimate/bias_projection.hpp"
#include "magrec/estimate/covariance.hpp"
#include "projected_residual_cost.hpp"

namespace magrec {

namespace {

using detail::EvaluationCache;
using detail::kNumScalarBlocks;
using detail::ProjectedResidualCost;
using detail::to_state;

struct SolveOutcome {
  bool converged = false;
  int iterations = 0;
  std::string message;
};

// One weighted least-squares solve with Ceres; updates q and x in place.
SolveOutcome solve_weighted(const ForwardModel& model, const Eigen::Matrix3Xd& h, const Eigen::VectorXd& weights,
                            const std::array<bool, kNumFitParameters>& fixed, const FitOptions& options,
                            Eigen::Vector4d& q, Eigen::Matrix<double, kNumScalarBlocks, 1>& x, EvaluationCache& cache) {
  ceres::Problem::Options problem_options;
  problem_options.manifold_ownership = ceres::TAKE_OWNERSHIP;
  problem_options.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  std::vector<double*> blocks;
  blocks.push_back(q.data());
  for (int b = 0; b < kNumScalarBlocks; ++b) blocks.push_back(x.data() + b);
  problem.AddResidualBlock(new ProjectedResidualCost(model, h, weights, cache), nullptr, blocks);
  problem.SetManifold(q.data(), new detail::BodyRotationManifold());
  if (fixed[kTheta1]) problem.SetParameterBlockConstant(q.data());
  for (int b = 0; b < kNumScalarBlocks; ++b) {
    if (fixed[static_cast<std::size_t>(3 + b)]) problem.SetParameterBlockConstant(x.data() + b);
  }
  double* lambda = x.data() + (kLambda - 3);
  double* mu = x.data() + (kMu - 3);
  if (!fixed[kLambda]) problem.SetParameterLowerBound(lambda, 0, 1e-3);
  if (!fixed[kMu]) {
    problem.SetParameterLowerBound(mu, 0, -1.0);
    problem.SetParameterUpperBound(mu, 0, 1.0);
  }

  ceres::Solver::Options solver_options;
  solver_options.minimizer_type = ceres::TRUST_REGION;
  solver_options.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  solver_options.linear_solver_type = ceres::DENSE_QR;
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
  ceres::Solver::Summary summary;
  ceres::Solve(solver_options, &problem, &summary);
  SolveOutcome out;
  out.converged = summary.termination_type == ceres::CONVERGENCE;
  out.iterations = summary.num_successful_steps + summary.num_unsuccessful_steps;
  out.message = summary.message;
  if (summary.termination_type == ceres::FAILURE && summary.iterations.empty()) {
    throw NumericalError("fit: the model cannot be evaluated at the initial values (" + summary.message + ")");
  }
  return out;
}

double robust_weight(RobustLoss loss, double s) {
  switch (loss) {
    case RobustLoss::kHuber:
      return s <= 1.0 ? 1.0 : 1.0 / std::sqrt(s);
    case RobustLoss::kCauchy:
      return 1.0 / (1.0 + s);
    case RobustLoss::kNone:
      break;
  }
  return 1.0;
}

void check_inputs(const ForwardModel& model, const Eigen::Matrix3Xd& h, const FitOptions& options, int num_free) {
  const auto n = static_cast<Eigen::Index>(model.times_s().size());
  if (h.cols() != n) {
    throw InputError(fmt::format("fit: {} measurement columns for {} model times", h.cols(), n));
  }
  if (!h.allFinite()) throw InputError("fit: the measurements contain a non-finite value");
  if (3 * n - num_free - 3 <= 0) {
    throw InputError(fmt::format("fit: {} measurements (3N = {}) are too few for {} free parameters and 3 biases", n,
                                 3 * n, num_free));
  }
  if (options.max_iterations < 0) throw InputError(InputLocation{"", 0, "max_iterations"}, "must be >= 0");
  if (options.robust_loss != RobustLoss::kNone && !(options.robust_scale_nT > 0.0)) {
    throw InputError(InputLocation{"", 0, "robust_scale_nT"}, "a robust loss needs a positive scale in nT");
  }
}

// Statistics at the solution; fills everything in `result` but the solver fields.
void evaluate_solution(const ForwardModel& model, const Eigen::Matrix3Xd& h, const Eigen::VectorXd& weights,
                       const std::array<bool, kNumFitParameters>& fixed, const FitOptions& options,
                       const Eigen::Vector4d& q, const Eigen::Matrix<double, kNumScalarBlocks, 1>& x,
                       EvaluationCache& cache, FitResult& result) {
  RotationalState state;
  ModelParameters params;
  to_state(q, x, state, params);
  Eigen::Matrix3Xd h_model;
  Eigen::MatrixXd jac;
  const bool want_jacobian = options.compute_covariance;
  if (cache.valid && cache.q == q && cache.x == x) {
    h_model = cache.h;
    jac = cache.jacobian;
  } else {
    model.predict(state, params, h_model, want_jacobian ? &jac : nullptr);
  }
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
  result.h_model_nT = h_model;
  Eigen::Matrix3Xd e = h - h_model;
  result.bias_nT = project_out_bias(e, &weights);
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
  result.degrees_of_freedom = 3.0 * weights.sum() - m - 3.0;
  const double sigma2 =
      result.degrees_of_freedom > 0.0 ? phi / result.degrees_of_freedom : std::numeric_limits<double>::quiet_NaN();
  result.sigma_nT = std::sqrt(sigma2);
  if (!want_jacobian) return;

  Eigen::MatrixXd jp = jac;
  const Eigen::MatrixXd mean_rows = project_out_bias_jacobian(jp, &weights);
  for (Eigen::Index k = 0; k < n; ++k) jp.middleRows(3 * k, 3) *= std::sqrt(weights[k]);
  Eigen::MatrixXd jf(jp.rows(), m);
  Eigen::MatrixXd mean_f(3, m);
  for (int c = 0; c < m; ++c) {
    jf.col(c) = jp.col(result.free_indices[static_cast<std::size_t>(c)]);
    mean_f.col(c) = mean_rows.col(result.free_indices[static_cast<std::size_t>(c)]);
  }
  const CovarianceAnalysis cov = analyse_covariance(jf, sigma2, options.rank_tolerance);
  result.covariance = cov.covariance;
  result.correlation = cov.correlation;
  result.singular_values = cov.singular_values;
  result.condition_number = cov.condition_number;
  for (int c = 0; c < m; ++c) {
    result.sigma[static_cast<std::size_t>(result.free_indices[static_cast<std::size_t>(c)])] = cov.sigma[c];
  }
  const Eigen::Matrix3d bias_cov =
      sigma2 / weights.sum() * Eigen::Matrix3d::Identity() + mean_f * cov.covariance * mean_f.transpose();
  for (int i = 0; i < 3; ++i) result.bias_sigma_nT[i] = std::sqrt(std::max(bias_cov(i, i), 0.0));
  if (m == 0) result.bias_sigma_nT = Eigen::Vector3d::Constant(std::sqrt(sigma2 / weights.sum()));

  // Undetermined and correlated parameters: one sentence per cause (correlation_diagnosis.hpp).
  for (const std::string& sentence : diagnose_correlations(result, options.correlation_warning).sentences)
    result.warnings.push_back(sentence);
  if (std::isfinite(cov.condition_number) && cov.condition_number > 1e8 && cov.undetermined.empty()) {
    result.warnings.push_back(fmt::format("ill-conditioned problem: condition number {:.3g}", cov.condition_number));
  }
}

}  // namespace

FitResult fit(const ForwardModel& model, const Eigen::Matrix3Xd& h_measured_nT, const InitialGuess& initial,
              const FitOptions& options) {
  const std::array<bool, kNumFitParameters> fixed = options.fixed.mask();
  const int num_free = static_cast<int>(std::count(fixed.begin(), fixed.end(), false));
  check_inputs(model, h_measured_nT, options, num_free);

  RotationalState state = initial.state;
  ModelParameters params = initial.parameters;
  options.fixed.apply(state, params);
  const double qn = state.q_body_to_teme.norm();
  if (!(qn > 0.0) || !std::isfinite(qn)) throw InputError(InputLocation{"", 0, "quaternion"}, "not a valid quaternion");
  state.q_body_to_teme /= qn;
  if (!inertia_ratios_physical(params.lambda, params.mu)) {
    if (fixed[kLambda] && fixed[kMu]) {
      throw InputError(InputLocation{"", 0, "lambda, mu"},
                       fmt::format("lambda = {}, mu = {} are not physical inertia ratios", params.lambda, params.mu));
    }
    clamp_inertia_ratios(params.lambda, params.mu);
  }
  Eigen::Vector4d q = state.q_body_to_teme;
  const auto packed = pack_parameters(state, params);
  Eigen::Matrix<double, kNumScalarBlocks, 1> x = packed.tail<kNumScalarBlocks>();

  const Eigen::Index n = h_measured_nT.cols();
  Eigen::VectorXd weights = Eigen::VectorXd::Ones(n);
  EvaluationCache cache;
  FitResult result;
  SolveOutcome outcome;
  outcome.converged = true;
  outcome.message = "evaluated at the initial values (max_iterations = 0)";
  if (options.max_iterations > 0 && num_free > 0) {
    outcome = solve_weighted(model, h_measured_nT, weights, fixed, options, q, x, cache);
    if (options.robust_loss != RobustLoss::kNone) {
      const double scale2 = options.robust_scale_nT * options.robust_scale_nT;
      int total = outcome.iterations;
      bool settled = false;
      for (int pass = 0; pass < options.max_reweightings; ++pass) {
        RotationalState st;
        ModelParameters pr;
        to_state(q, x, st, pr);
        Eigen::Matrix3Xd h_model;
        model.predict(st, pr, h_model, nullptr);
        Eigen::Matrix3Xd e = h_measured_nT - h_model;
        project_out_bias(e, &weights);
        Eigen::VectorXd next(n);
        for (Eigen::Index k = 0; k < n; ++k)
          next[k] = robust_weight(options.robust_loss, e.col(k).squaredNorm() / scale2);
        const double change = (next - weights).cwiseAbs().maxCoeff();
        weights = next;
        if (change < 1e-6) {
          settled = true;
          break;
        }
        outcome = solve_weighted(model, h_measured_nT, weights, fixed, options, q, x, cache);
        total += outcome.iterations;
      }
      outcome.iterations = total;
      if (!settled) {
        outcome.converged = false;
        outcome.message += "; robust reweighting did not settle";
      }
    }
  } else if (num_free == 0) {
    outcome.message = "every parameter is fixed: evaluated at the given values";
  }
  evaluate_solution(model, h_measured_nT, weights, fixed, options, q, x, cache, result);
  result.converged = outcome.converged;
  result.iterations = outcome.iterations;
  result.termination = outcome.message;
  if (!outcome.converged) {
    result.warnings.push_back(fmt::format("fit did not converge: {}", outcome.message));
    std::rotate(result.warnings.rbegin(), result.warnings.rbegin() + 1, result.warnings.rend());
  }
  return result;
}

double functional_phi(const ForwardModel& model, const Eigen::Matrix3Xd& h_measured_nT, const InitialGuess& at) {
  RotationalState state = at.state;
  state.q_body_to_teme /= state.q_body_to_teme.norm();
  Eigen::Matrix3Xd h_model;
  model.predict(state, at.parameters, h_model, nullptr);
  Eigen::Matrix3Xd e = h_measured_nT - h_model;
  project_out_bias(e, nullptr);
  return e.squaredNorm();
}

IndexRange select_interval(const std::vector<UtcInstant>& times, const UtcInstant* from, const UtcInstant* to) {
  IndexRange r{0, times.size()};
  if (from != nullptr) {
    r.begin = static_cast<std::size_t>(std::lower_bound(times.begin(), times.end(), *from) - times.begin());
  }
  if (to != nullptr) {
    r.end = static_cast<std::size_t>(std::upper_bound(times.begin(), times.end(), *to) - times.begin());
  }
  if (r.end < r.begin) r.end = r.begin;
  return r;
}

}  // namespace magrec
