// The local fit: Ceres Levenberg–Marquardt on the residuals with the linear terms (bias, and the
// calibration S and drift when asked) eliminated, with the model's analytic Jacobian, optional
// IRLS robust loss, the formal errors at the minimum, and the default choice of the calibration.
// Units: nT (device frame D), s since t1, parameters as in parameters.hpp.
#include "magrec/estimate/fit.hpp"

#include <ceres/ceres.h>

#include <fmt/format.h>
#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <optional>
#include <utility>
#include <vector>

#include "attitude_manifold.hpp"
#include "fit_problem.hpp"
#include "fit_statistics.hpp"
#include "gyro_residual_cost.hpp"
#include "magrec/core/error.hpp"
#include "magrec/core/robust_stats.hpp"
#include "magrec/dynamics/device_matrix.hpp"
#include "magrec/estimate/bias_projection.hpp"
#include "magrec/estimate/body_frame_convention.hpp"
#include "magrec/estimate/covariance.hpp"
#include "magrec/estimate/linear_terms.hpp"
#include "projected_residual_cost.hpp"

namespace magrec {

namespace {

using detail::EvaluationCache;
using detail::kNumScalarBlocks;
using detail::ProjectedResidualCost;
using detail::to_state;

LinearTermsSpec linear_spec(const FitOptions& options) {
  return LinearTermsSpec{options.calibration, options.bias_drift, options.held_linear_terms, options.bias_regressors};
}

// The relative excess of the model's final cost over the coarse model's cost at the start beyond
// which the coarse phase is taken to have misled the fit. At one point the two costs differ by
// ~(2 Σ r·e + Σ e²) / Σ r² ~ 2|e| / (σ √(3N)) + |e|²/σ², e the coarse model's error (≲ 1 nT on
// 3.6-h sessions at 1e4): below the margin unless σ is a few nT, where a needless restart from
// the start costs time, not accuracy.
constexpr double kCoarseStartMargin = 1e-3;

struct SolveOutcome {
  bool converged = false;
  int iterations = 0;
  std::string message;
  double initial_cost = 0.0, final_cost = 0.0;  // Ceres' ½ Σ r²
};

// The decrease of Ceres' cost ½|r|² that its first Levenberg–Marquardt step from the problem's
// current values would bring by the step's own linear model: (JᵀJ + D/R) δ = −g with g = Jᵀ r,
// D = diag(JᵀJ) and R Ceres' initial trust-region radius (tangent space; columns scaled to unit
// norm, as Ceres' Jacobi scaling does; zero columns, of constant blocks, take no step). Near a
// minimum the actual decrease is this one's (on the example's fine phase: predicted 1.760, Ceres'
// step 1.758, ρ 0.999; the undamped Gauss–Newton value 1.767). `cost` receives the cost. Bounds
// are ignored: that can only overstate the decrease.
double predicted_first_step_decrease(ceres::Problem& problem, double& cost) {
  std::vector<double> gradient;
  ceres::CRSMatrix jacobian;
  if (!problem.Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr, &gradient, &jacobian))
    return std::numeric_limits<double>::infinity();
  const int n = jacobian.num_cols;
  Eigen::MatrixXd normal = Eigen::MatrixXd::Zero(n, n);
  Eigen::VectorXd row(n);
  for (int i = 0; i < jacobian.num_rows; ++i) {
    row.setZero();
    for (int k = jacobian.rows[static_cast<std::size_t>(i)]; k < jacobian.rows[static_cast<std::size_t>(i) + 1]; ++k)
      row[jacobian.cols[static_cast<std::size_t>(k)]] = jacobian.values[static_cast<std::size_t>(k)];
    normal.selfadjointView<Eigen::Lower>().rankUpdate(row);
  }
  normal = normal.selfadjointView<Eigen::Lower>();
  Eigen::VectorXd g = Eigen::Map<const Eigen::VectorXd>(gradient.data(), n);
  for (int j = 0; j < n; ++j) {
    const double d = normal(j, j) > 0.0 ? 1.0 / std::sqrt(normal(j, j)) : 0.0;
    normal.row(j) *= d;
    normal.col(j) *= d;
    g[j] *= d;
    if (d == 0.0) normal(j, j) = 1.0;
  }
  const double damping = 1.0 / ceres::Solver::Options().initial_trust_region_radius;
  const Eigen::MatrixXd damped = normal + damping * Eigen::MatrixXd::Identity(n, n);
  const Eigen::VectorXd step = -damped.ldlt().solve(g);
  return -(g.dot(step) + 0.5 * step.dot(normal * step));
}

// One weighted least-squares solve with Ceres; updates q and x in place. With `near_minimum` (the
// coarse model's minimum as the start) it predicts Ceres' function-tolerance test instead of
// spending a trial step on it (predicted_first_step_decrease).
SolveOutcome solve_weighted(const ForwardModel& model, const Eigen::Matrix3Xd& h, const Eigen::VectorXd& weights,
                            const std::array<bool, kNumFitParameters>& fixed, const FitOptions& options,
                            int torque_axis, const double* prior_noise_nT, const double* gyro_weight,
                            Eigen::Vector4d& q, Eigen::Matrix<double, kNumScalarBlocks, 1>& x, EvaluationCache& cache,
                            const ForwardModel* coarse = nullptr, bool near_minimum = false) {
  if (coarse) {
    // First on the loosened model to its minimum, then on the model from there (FitOptions::
    // coarse_tolerance_factor): the answer is the model's. Should the coarse minimum lead the
    // model's descent to a cost above the start's, the model starts again from the start.
    const Eigen::Vector4d q_start = q;
    const Eigen::Matrix<double, kNumScalarBlocks, 1> x_start = x;
    EvaluationCache coarse_cache;
    const SolveOutcome first = solve_weighted(*coarse, h, weights, fixed, options, torque_axis, prior_noise_nT,
                                              gyro_weight, q, x, coarse_cache);
    SolveOutcome out = solve_weighted(model, h, weights, fixed, options, torque_axis, prior_noise_nT, gyro_weight, q, x,
                                      cache, nullptr, true);
    out.iterations += first.iterations;
    if (out.final_cost > first.initial_cost * (1.0 + kCoarseStartMargin)) {
      q = q_start;
      x = x_start;
      const int spent = out.iterations;
      out = solve_weighted(model, h, weights, fixed, options, torque_axis, prior_noise_nT, gyro_weight, q, x, cache);
      out.iterations += spent;
    }
    return out;
  }
  ceres::Problem::Options problem_options;
  problem_options.manifold_ownership = ceres::TAKE_OWNERSHIP;
  problem_options.cost_function_ownership = ceres::TAKE_OWNERSHIP;
  ceres::Problem problem(problem_options);
  // With λ and μ both free the solver works in (k3, μ) (projected_residual_cost.hpp): the domain
  // is a box and the near-axisymmetric valley straight. `xs` holds the solver's coordinates.
  const bool inertia_k3 = detail::solve_inertia_in_k3(options, fixed);
  Eigen::Matrix<double, kNumScalarBlocks, 1> xs = x;
  if (inertia_k3) detail::inertia_to_k3(xs[kLambda - 3], xs[kMu - 3]);
  detail::ScalarBlocks blocks;
  for (int b = 0; b < kNumScalarBlocks; ++b) blocks[static_cast<std::size_t>(b)] = xs.data() + b;
  detail::add_session_residual_block(problem,
                                     new ProjectedResidualCost(model, h, weights, cache, true, linear_spec(options),
                                                               inertia_k3, torque_axis, Calibration::kNone, true),
                                     q.data(), blocks, fixed, inertia_k3);
  detail::add_prior_block(problem, options.priors, blocks, inertia_k3, prior_noise_nT);
  if (options.gyro) {
    std::vector<double*> gyro_blocks{q.data()};
    gyro_blocks.insert(gyro_blocks.end(), blocks.begin(), blocks.end());
    problem.AddResidualBlock(new detail::GyroResidualCost(*options.gyro, gyro_weight, inertia_k3, torque_axis), nullptr,
                             gyro_blocks);
  }
  ceres::Solver::Options solver_options = detail::local_fit_solver_options(options, ceres::DENSE_QR);
  ceres::Solver::Summary summary;
  SolveOutcome out;
  const auto solve = [&](int max_iterations) {
    solver_options.max_num_iterations = max_iterations;
    ceres::Solve(solver_options, &problem, &summary);
    if (summary.termination_type == ceres::FAILURE && summary.iterations.empty()) {
      throw NumericalError("fit: the model cannot be evaluated at the initial values (" + summary.message + ")");
    }
    if (out.iterations == 0) out.initial_cost = summary.initial_cost;
    out.converged = summary.termination_type == ceres::CONVERGENCE;
    out.iterations += summary.num_successful_steps + summary.num_unsuccessful_steps;
    out.message = summary.message;
    out.final_cost = summary.final_cost;
  };
  // Ceres' function-tolerance test is judged on a trial step: its last evaluation is a step beyond
  // the solution that it then rejects, an integration with sensitivities for nothing. From the
  // coarse model's minimum the model's own is one step away (often none), so there the decrease
  // Ceres' next step would bring is predicted from the Jacobian already evaluated (in the cache,
  // for Ceres and for the statistics): at the start and after one step. At or below ftol × cost
  // the point is the minimum by Ceres' criterion; otherwise Ceres goes on.
  bool finished = false;
  int steps_taken = 0;  // by solve(1) below (Ceres counts its iteration 0 as well)
  {
    // Ceres starts a problem with bounds from Plus(x, 0), which renormalises q (to the last bit):
    // the start is checked (and the prediction below made) at the point Ceres then evaluates, so
    // that its cache entry serves Ceres' first evaluation.
    const detail::BodyRotationManifold manifold;
    const double zero[3] = {0.0, 0.0, 0.0};
    for (int i = 0; i < 4; ++i) {
      Eigen::Vector4d settled;
      if (!manifold.Plus(q.data(), zero, settled.data()) || settled == q) break;
      q = settled;
    }
  }
  // A start the model cannot be evaluated at is an error; checked here because Ceres would first
  // log its failure on stderr.
  if (double cost = 0.0; !problem.Evaluate(ceres::Problem::EvaluateOptions(), &cost, nullptr, nullptr, nullptr))
    throw NumericalError("fit: the model cannot be evaluated at the initial values");
  for (int steps = 0; near_minimum && !finished && steps <= 1 && steps < options.max_iterations; ++steps) {
    double cost = 0.0;
    const double predicted = predicted_first_step_decrease(problem, cost);
    if (steps == 0) out.initial_cost = cost;
    if (predicted <= options.function_tolerance * cost) {
      out.converged = finished = true;
      out.final_cost = cost;
      out.message = fmt::format(
          "Function tolerance reached: the next step would lower the cost by {:.3g} of it (predicted) <= {:.3g}",
          predicted / cost, options.function_tolerance);
    } else if (steps == 0) {
      solve(1);
      steps_taken = 1;
      finished = summary.termination_type != ceres::NO_CONVERGENCE;  // converged (or failed) in that step
    }
  }
  if (!finished) solve(options.max_iterations - steps_taken);
  x = xs;
  if (inertia_k3) x[kLambda - 3] = detail::lambda_from_k3(xs[kLambda - 3], xs[kMu - 3]);
  return out;
}

// The automatic scale of a robust loss: 3 robust σ per component of the residuals of the plain
// fit, σ = median |r_n| / kChi3Median (the median of a χ with 3 degrees of freedom).
double automatic_robust_scale(const ForwardModel& model, const Eigen::Matrix3Xd& h, int torque_axis,
                              const Eigen::Vector4d& q, const Eigen::Matrix<double, kNumScalarBlocks, 1>& x) {
  RotationalState st;
  ModelParameters pr;
  to_state(q, x, torque_axis, st, pr);
  Eigen::Matrix3Xd h_model;
  model.predict(st, pr, h_model, nullptr);
  Eigen::Matrix3Xd e = h - h_model;
  project_out_bias(e, nullptr);
  std::vector<double> norms(static_cast<std::size_t>(e.cols()));
  for (std::size_t k = 0; k < norms.size(); ++k) norms[k] = e.col(static_cast<Eigen::Index>(k)).norm();
  return std::max(3.0 * median_of(std::move(norms)) / kChi3Median, 1e-9);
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

// Number of linear terms the options estimate (validating the mode and the held names).
int num_free_linear_terms(const FitOptions& options) {
  const LinearTermsSpec spec = linear_spec(options);
  const std::vector<std::string> names = linear_term_names(spec);
  for (const auto& [name, value] : spec.held) {
    if (std::find(names.begin(), names.end(), name) == names.end())
      throw InputError(InputLocation{"", 0, "held_linear_terms"},
                       fmt::format("'{}' is not a linear term of calibration '{}'{}", name,
                                   calibration_name(spec.calibration), spec.bias_drift ? " with drift" : ""));
    if (!std::isfinite(value))
      throw InputError(InputLocation{"", 0, "held_linear_terms"}, fmt::format("'{}' held at a non-finite value", name));
  }
  return static_cast<int>(names.size() - spec.held.size());
}

void check_inputs(const ForwardModel& model, const Eigen::Matrix3Xd& h, const FitOptions& options, int num_free) {
  const auto n = static_cast<Eigen::Index>(model.times_s().size());
  if (h.cols() != n) {
    throw InputError(fmt::format("fit: {} measurement columns for {} model times", h.cols(), n));
  }
  if (!h.allFinite()) throw InputError("fit: the measurements contain a non-finite value");
  const int num_linear = num_free_linear_terms(options);
  if (3 * n - num_free - num_linear <= 0) {
    throw InputError(
        num_linear == 3
            ? fmt::format("fit: {} measurements (3N = {}) are too few for {} free parameters and 3 biases", n, 3 * n,
                          num_free)
            : fmt::format("fit: {} measurements (3N = {}) are too few for {} free parameters and {} linear terms "
                          "(calibration, bias, drift)",
                          n, 3 * n, num_free, num_linear));
  }
  if (options.max_iterations < 0) throw InputError(InputLocation{"", 0, "max_iterations"}, "must be >= 0");
  if (options.gyro) {
    const GyroData& g = *options.gyro;
    if (!g.model || g.omega_device_rad_s.cols() != static_cast<Eigen::Index>(g.model->times_s().size()) ||
        g.omega_device_rad_s.cols() < 2)
      throw InputError(InputLocation{"", 0, "gyro"}, "the gyro data need a model on their times and 2 samples or more");
    if (std::abs(g.model->environment().t1().seconds_since(model.t1())) > 1e-6)
      throw InputError(InputLocation{"", 0, "gyro"},
                       fmt::format("the gyro's times start at {}, the magnetometer's at {}: they must share t1",
                                   g.model->environment().t1().iso8601(3), model.t1().iso8601(3)));
  }
  if (options.robust_loss != RobustLoss::kNone && !(options.robust_scale_nT >= 0.0)) {
    throw InputError(InputLocation{"", 0, "robust_scale_nT"}, "must be >= 0 nT (0: automatic)");
  }
}

// The gyro's figures at the solution (result.gyro) and, with `rows` non-null, its rows of the
// information, w P ∂ω̂/∂x on the free parameters (w = σ_m/σ_g), and the mean rows Ḡ of ∂ω̂/∂x.
void evaluate_gyro_solution(const GyroData& gyro, int torque_axis, const Eigen::Vector4d& q,
                            const Eigen::Matrix<double, kNumScalarBlocks, 1>& x, double sigma_m_nT, FitResult& result,
                            Eigen::MatrixXd* rows, Eigen::MatrixXd* mean_rows) {
  RotationalState state;
  ModelParameters params;
  to_state(q, x, torque_axis, state, params);
  const detail::GyroEvaluation e = detail::evaluate_gyro(gyro, state, params, rows != nullptr);
  GyroFusionResult& g = result.gyro;
  g.used = true;
  g.samples = static_cast<int>(gyro.omega_device_rad_s.cols());
  g.residual_sigma_rad_s = detail::gyro_residual_sigma(e);
  g.sigma_estimated = gyro.sigma_rad_s == 0.0;
  g.sigma_rad_s = g.sigma_estimated ? g.residual_sigma_rad_s : gyro.sigma_rad_s;
  g.weight_nT_per_rad_s = sigma_m_nT / g.sigma_rad_s;
  g.bias_rad_s = e.bias_rad_s;
  g.rms_rad_s = (e.residual_rad_s.array().square().rowwise().mean()).sqrt();
  if (rows == nullptr) return;
  rows->resize(e.projected_jacobian.rows(), result.num_free);
  mean_rows->resize(3, result.num_free);
  for (int c = 0; c < result.num_free; ++c) {
    const int j = result.free_indices[static_cast<std::size_t>(c)];
    rows->col(c) = g.weight_nT_per_rad_s * e.projected_jacobian.col(j);
    mean_rows->col(c) = e.mean_jacobian.col(j);
  }
}

// Statistics at the solution; fills everything in `result` but the solver fields.
void evaluate_solution(const ForwardModel& model, const Eigen::Matrix3Xd& h, const Eigen::VectorXd& weights,
                       const std::array<bool, kNumFitParameters>& fixed, const FitOptions& options, int torque_axis,
                       const Eigen::Vector4d& q, const Eigen::Matrix<double, kNumScalarBlocks, 1>& x,
                       EvaluationCache& cache, FitResult& result) {
  const LinearTermsSpec spec = linear_spec(options);
  detail::SolutionJacobian jacobian;
  detail::evaluate_fit_values(model, h, weights, fixed, spec, torque_axis, q, x, cache, result,
                              options.compute_covariance ? &jacobian : nullptr);
  Eigen::MatrixXd gyro_rows, gyro_mean_rows;
  if (options.gyro)
    evaluate_gyro_solution(*options.gyro, torque_axis, q, x, result.sigma_nT, result,
                           options.compute_covariance ? &gyro_rows : nullptr, &gyro_mean_rows);
  if (!options.compute_covariance) return;
  // The covariance needs only the normal matrix: 16 rows of the triangular factor, not the 3N.
  if (jacobian.projected.rows() > kNumFitParameters + 1) jacobian.projected = detail::reduce_rows(jacobian.projected);
  const int m = result.num_free;
  Eigen::MatrixXd jf(jacobian.projected.rows(), m);
  for (int c = 0; c < m; ++c) jf.col(c) = jacobian.projected.col(result.free_indices[static_cast<std::size_t>(c)]);
  const double sigma2 = result.degrees_of_freedom > 0.0 ? result.phi_nT2 / result.degrees_of_freedom
                                                        : std::numeric_limits<double>::quiet_NaN();
  // The data's rows: the magnetometer's, then the gyro's (their weight makes σ² common to both).
  Eigen::MatrixXd data(jf.rows() + gyro_rows.rows(), m);
  data.topRows(jf.rows()) = jf;
  // (Without a gyro it is 0 x 0, and assigning that to a 0 x m block is an Eigen assertion.)
  if (gyro_rows.rows() > 0) data.bottomRows(gyro_rows.rows()) = gyro_rows;
  if (options.gyro) {
    const CovarianceAnalysis magnetometer = analyse_covariance(jf, sigma2, options.rank_tolerance);
    std::vector<double>& sigma_m = result.gyro.sigma_magnetometer_only;
    sigma_m.resize(static_cast<std::size_t>(m));
    for (int i = 0; i < m; ++i) sigma_m[static_cast<std::size_t>(i)] = std::sqrt(magnetometer.covariance(i, i));
  }
  // With priors, the posterior covariance σ² (J̃ᵀJ̃ + σ² Jpᵀ Jp)⁻¹: the priors' rows σ Jp below.
  Eigen::MatrixXd augmented = data;
  const Eigen::Matrix<double, kNumFitParameters, 1> x_all =
      Eigen::Map<const Eigen::Matrix<double, kNumFitParameters, 1>>(result.value.data());
  if (!options.priors.empty()) {
    const PriorRows rows = prior_rows(options.priors, x_all);
    augmented.conservativeResize(data.rows() + rows.jacobian.rows(), Eigen::NoChange);
    for (int c = 0; c < m; ++c)
      augmented.col(c).tail(rows.jacobian.rows()) =
          std::sqrt(sigma2) * rows.jacobian.col(result.free_indices[static_cast<std::size_t>(c)]);
  }
  const CovarianceAnalysis cov = analyse_covariance(augmented, sigma2, options.rank_tolerance);
  detail::fill_fit_statistics(cov, sigma2, jacobian, spec, options.correlation_warning, result);
  if (options.gyro) {
    // Cov b_g = σ_g²/M I + Ḡ Cov Ḡᵀ, Ḡ the mean rows of ∂ω̂/∂x (b_g = mean(ω_g − ω̂)).
    const double sg2 = result.gyro.sigma_rad_s * result.gyro.sigma_rad_s;
    const Eigen::Matrix3d cov_b = sg2 / static_cast<double>(result.gyro.samples) * Eigen::Matrix3d::Identity() +
                                  gyro_mean_rows * cov.covariance * gyro_mean_rows.transpose();
    result.gyro.bias_sigma_rad_s = cov_b.diagonal().cwiseSqrt();
  }
  if (options.priors.empty()) return;
  const CovarianceAnalysis cov_data = analyse_covariance(data, sigma2, options.rank_tolerance);
  result.prior = summarise_priors(options.priors, x_all, result.free_indices, cov.covariance, cov_data.covariance,
                                  std::sqrt(sigma2), result.warnings);
}

// The residual σ [nT] of the data at (q, x), as evaluate_fit_values gives it.
double data_sigma_nT(const ForwardModel& model, const Eigen::Matrix3Xd& h, const Eigen::VectorXd& weights,
                     const std::array<bool, kNumFitParameters>& fixed, const FitOptions& options, int torque_axis,
                     const Eigen::Vector4d& q, const Eigen::Matrix<double, kNumScalarBlocks, 1>& x,
                     EvaluationCache& cache) {
  FitResult values;
  detail::evaluate_fit_values(model, h, weights, fixed, linear_spec(options), torque_axis, q, x, cache, values,
                              nullptr);
  return values.sigma_nT;
}

// A prior on a parameter the fit holds is refused: it would say nothing, and look as if it did.
void check_priors(const FitOptions& options, const std::array<bool, kNumFitParameters>& fixed, bool hold_device) {
  for (const ParameterPrior& p : options.priors)
    for (int index : p.indices)
      if (fixed[static_cast<std::size_t>(index)])
        throw InputError(InputLocation{"", 0, "prior"},
                         fmt::format("'{}' has a prior ({}) but is held fixed{}: drop the prior or free the parameter",
                                     fit_parameter_names()[static_cast<std::size_t>(index)], p.text,
                                     hold_device && index >= kGamma ? " (a full calibration holds the device angles)"
                                     : index == kEpsilon            ? " (epsilon needs a torque axis)"
                                     : index == kEpsilonRate ? " (epsilon_rate needs a torque axis and --torque-rate)"
                                                             : ""));
}

}  // namespace

FitResult fit(const ForwardModel& model, const Eigen::Matrix3Xd& h_measured_nT, const InitialGuess& initial,
              const FitOptions& options) {
  // Without a torque axis ε is held at 0 (and counts nowhere).
  const int torque_axis = fit_torque_axis(options.torque_axis, initial.parameters);
  const bool torque_rate = fit_torque_rate(options.torque_rate, torque_axis, initial.parameters);
  std::array<bool, kNumFitParameters> fixed = fit_fixed_mask(options.fixed, torque_axis, torque_rate);
  // A full S absorbs the device rotation A (S A is then a general matrix): the device angles are
  // held, at their initial values.
  const bool hold_device =
      options.calibration == Calibration::kFull && !(fixed[kGamma] && fixed[kAlpha] && fixed[kBeta]);
  if (hold_device) fixed[kGamma] = fixed[kAlpha] = fixed[kBeta] = true;
  const int num_free = static_cast<int>(std::count(fixed.begin(), fixed.end(), false));
  check_inputs(model, h_measured_nT, options, num_free);
  check_priors(options, fixed, hold_device);

  RotationalState state = initial.state;
  ModelParameters params = initial.parameters;
  options.fixed.apply(state, params);
  start_torque_axis(params, torque_axis, initial.parameters.torque_axis, options.fixed);
  const double qn = state.q_body_to_teme.norm();
  if (!(qn > 0.0) || !std::isfinite(qn)) throw InputError(InputLocation{"", 0, "quaternion"}, "not a valid quaternion");
  state.q_body_to_teme /= qn;
  std::string constraint;
  if (hold_device)
    constraint = fmt::format(
        "device angles gamma, alpha, beta held at ({:.6g}, {:.6g}, {:.6g}) rad, their initial "
        "values: a full S absorbs the rotation A",
        params.gamma_rad, params.alpha_rad, params.beta_rad);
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
  // With priors, σ̂ (their weight against the data) is iterated to the σ of the solution it gives;
  // with a gyro, its weight σ_m/σ_g likewise (σ_g too when it is estimated).
  double prior_noise_nT = 0.0, gyro_weight = 0.0;
  const auto reweigh = [&]() {
    prior_noise_nT = data_sigma_nT(model, h_measured_nT, weights, fixed, options, torque_axis, q, x, cache);
    if (!options.gyro) return;
    double sigma_g = options.gyro->sigma_rad_s;
    if (sigma_g == 0.0) {
      RotationalState st;
      ModelParameters pr;
      to_state(q, x, torque_axis, st, pr);
      sigma_g = detail::gyro_residual_sigma(detail::evaluate_gyro(*options.gyro, st, pr, false));
    }
    gyro_weight = prior_noise_nT / std::max(sigma_g, 1e-12);
  };
  int weight_passes = 0;
  // The coarse model serves the first solve only: the reweighted ones start next to the minimum.
  std::unique_ptr<ForwardModel> coarse;
  if (options.coarse_tolerance_factor > 1.0) coarse = model.loosened(options.coarse_tolerance_factor);
  const auto solve = [&]() {
    const auto once = [&]() {
      const SolveOutcome o = solve_weighted(model, h_measured_nT, weights, fixed, options, torque_axis, &prior_noise_nT,
                                            &gyro_weight, q, x, cache, coarse.get());
      coarse.reset();
      return o;
    };
    if (options.priors.empty() && !options.gyro) return once();
    reweigh();
    SolveOutcome total;
    for (int pass = 0;; ++pass) {
      const SolveOutcome o = once();
      total.iterations += o.iterations;
      total.converged = o.converged;
      total.message = o.message;
      const double sigma_before = prior_noise_nT, weight_before = gyro_weight;
      reweigh();
      weight_passes = pass + 1;
      const bool settled = std::abs(prior_noise_nT - sigma_before) <= 1e-3 * sigma_before &&
                           std::abs(gyro_weight - weight_before) <= 1e-3 * weight_before;
      if (settled) break;
      if (pass == 9) {
        total.converged = false;
        total.message += options.gyro ? "; the weights of the gyro against the magnetometer did not settle in 10 solves"
                                      : "; the residual sigma weighing the priors did not settle in 10 solves";
        break;
      }
    }
    return total;
  };
  if (options.max_iterations > 0 && num_free > 0) {
    outcome = solve();
    if (options.robust_loss != RobustLoss::kNone) {
      double scale_nT = options.robust_scale_nT;
      if (scale_nT == 0.0) scale_nT = automatic_robust_scale(model, h_measured_nT, torque_axis, q, x);
      result.robust_scale_nT = scale_nT;
      const double scale2 = scale_nT * scale_nT;
      int total = outcome.iterations;
      bool settled = false;
      for (int pass = 0; pass < options.max_reweightings; ++pass) {
        RotationalState st;
        ModelParameters pr;
        to_state(q, x, torque_axis, st, pr);
        Eigen::Matrix3Xd h_model;
        model.predict(st, pr, h_model, nullptr);
        Eigen::Matrix3Xd e = h_measured_nT - h_model;
        LinearTerms(linear_spec(options), model.times_s(), weights, h_model).eliminate(e);
        Eigen::VectorXd next(n);
        for (Eigen::Index k = 0; k < n; ++k)
          next[k] = robust_weight(options.robust_loss, e.col(k).squaredNorm() / scale2);
        const double change = (next - weights).cwiseAbs().maxCoeff();
        weights = next;
        if (change < 1e-6) {
          settled = true;
          break;
        }
        outcome = solve();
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
  evaluate_solution(model, h_measured_nT, weights, fixed, options, torque_axis, q, x, cache, result);
  result.gyro.weight_passes = weight_passes;
  result.calibration.constraint = constraint;
  result.converged = outcome.converged;
  result.iterations = outcome.iterations;
  result.termination = outcome.message;
  if (!outcome.converged) {
    result.warnings.push_back(fmt::format("fit did not converge: {}", outcome.message));
    std::rotate(result.warnings.rbegin(), result.warnings.rbegin() + 1, result.warnings.rend());
  }
  return result;
}

std::string implausible_calibration(const Eigen::Matrix3d& s) {
  const Eigen::Matrix3d symmetric = 0.5 * (s + s.transpose());
  const Eigen::Vector3d eigenvalues = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(symmetric).eigenvalues();
  if (eigenvalues.minCoeff() >= 0.5 && eigenvalues.maxCoeff() <= 1.5) return "";
  return fmt::format(
      "the calibration matrix found is not a magnetometer's (eigenvalues {:.3f}, {:.3f}, {:.3f} of its "
      "symmetric part, outside [0.5, 1.5]): it compensates a wrong motion",
      eigenvalues[0], eigenvalues[1], eigenvalues[2]);
}

std::optional<InitialGuess> turned_device_start(const FitResult& r) {
  if (!r.free[kGamma] || !r.free[kAlpha] || !r.free[kBeta]) return std::nullopt;  // A as the user gave it
  const Eigen::Matrix3d& s = r.calibration.matrix;
  if (!(s - s.transpose()).isZero(1e-12 * std::max(1.0, s.norm()))) return std::nullopt;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eigen(s);
  const Eigen::Vector3d values = eigen.eigenvalues();
  if ((values.array() < 0.0).count() != 2) return std::nullopt;
  const Eigen::Matrix3d v = eigen.eigenvectors();
  const Eigen::Matrix3d turn = v * values.array().sign().matrix().asDiagonal() * v.transpose();
  const ModelParameters& p = r.parameters;
  const Eigen::Vector3d angles = device_angles_from_matrix(turn * device_matrix(p.gamma_rad, p.alpha_rad, p.beta_rad));
  InitialGuess start{r.initial_state, r.parameters};
  start.parameters.gamma_rad = angles[0];
  start.parameters.alpha_rad = angles[1];
  start.parameters.beta_rad = angles[2];
  return start;
}

FitResult fit_choosing_calibration(const ForwardModel& model, const Eigen::Matrix3Xd& h_measured_nT,
                                   const InitialGuess& initial, const FitOptions& options) {
  FitOptions none = options;
  none.calibration = Calibration::kNone;
  std::erase_if(none.held_linear_terms, [](const auto& item) { return is_calibration_entry_name(item.first); });
  FitResult r0 = fit(model, h_measured_nT, initial, none);
  FitOptions symmetric = options;
  symmetric.calibration = Calibration::kSymmetric;
  const double n_eff = 3.0 * r0.weights.sum();
  const int unknowns = r0.num_free + num_free_linear_terms(symmetric);
  const auto keep_none = [&](const std::string& why) {
    r0.calibration.chosen_by = "default rule: none, " + why;
    return r0;
  };
  if (n_eff < 10.0 * unknowns) {
    return keep_none(
        fmt::format("{:.0f} measured components are too few to consider a symmetric calibration (fewer "
                    "than 10 per unknown, {} unknowns)",
                    n_eff, unknowns));
  }
  // Φ with a symmetric S eliminated at the none minimum (no refit: ĝ = ĥ − Δ' t − Σ k r there, S = I).
  const auto& times = model.times_s();
  Eigen::Matrix3Xd g = r0.h_model_nT - varying_bias_nT(linear_spec(none), times, r0.calibration.value);
  Eigen::Matrix3Xd e = h_measured_nT - g;
  LinearTerms(linear_spec(symmetric), times, r0.weights, g).eliminate(e);
  double phi_symmetric = 0.0;
  for (Eigen::Index k = 0; k < e.cols(); ++k) phi_symmetric += r0.weights[k] * e.col(k).squaredNorm();
  const double statistic = phi_symmetric > 0.0 ? n_eff * std::log(r0.phi_nT2 / phi_symmetric) : 0.0;
  const double threshold = 6.0 * std::log(n_eff);
  r0.calibration.phi_none_nT2 = r0.phi_nT2;
  r0.calibration.phi_symmetric_nT2 = phi_symmetric;
  r0.calibration.selection_statistic = statistic;
  r0.calibration.selection_threshold = threshold;
  if (!(statistic > threshold)) {
    return keep_none(
        fmt::format("a symmetric calibration is not significant: 3N ln(Phi_none/Phi_symmetric) = {:.4g} "
                    "<= 6 ln(3N) = {:.4g} (Bayesian information criterion, S eliminated at the none "
                    "minimum)",
                    statistic, threshold));
  }
  // The symmetric refit from the none minimum, and if that fails or is refused from the caller's
  // start: a start fitted with a calibration (a report given back with --initial) can send the
  // fit without one far away (on SUCHAI-3's 10-min window 201 iterations, not converged), and the
  // symmetric fit from there did not converge either, while from the start it does. A refit whose
  // S is a 180° turn of the device axes, converged or not, is refitted with A turned back
  // (turned_device_start()): LM cannot take S's eigenvalues through 0 to a calibration near I
  // (SUCHAI-3 15:20-15:50: 201 iterations to 413 nT at eigenvalues −1.03, −0.97, 0.89).
  FitResult r1;
  std::string failure = "the symmetric refit did not converge, from the none minimum nor from the start";
  bool found = false;
  const auto plausible = [](const FitResult& r) { return implausible_calibration(r.calibration.matrix).empty(); };
  for (const InitialGuess& start : {InitialGuess{r0.initial_state, r0.parameters}, initial}) {
    try {
      r1 = fit(model, h_measured_nT, start, symmetric);
      if (const std::optional<InitialGuess> turned = turned_device_start(r1)) {
        r1 = fit(model, h_measured_nT, *turned, symmetric);
      }
      // A refit stopped by the cap on its way to a plausible S below the none minimum goes on
      // for 4× the cap (docs/estimation.md §6: on real data hundreds of small steps along a flat
      // valley; SUCHAI-3 15:20-15:50 needed 463). Not at an implausible S: at a wrong minimum
      // S absorbs part of any misfit, and that crawl would be for nothing.
      if (!r1.converged && r1.phi_nT2 < r0.phi_nT2 && plausible(r1)) {
        FitOptions longer = symmetric;
        longer.max_iterations = 4 * std::min(options.max_iterations, std::numeric_limits<int>::max() / 4);
        longer.coarse_tolerance_factor = 1.0;
        r1 = fit(model, h_measured_nT, InitialGuess{r1.initial_state, r1.parameters}, longer);
      }
    } catch (const NumericalError& error) {
      failure = fmt::format("the symmetric refit failed ({})", error.what());
      continue;
    }
    if (r1.converged && plausible(r1)) {
      found = true;
      break;
    }
    if (r1.converged) failure = "the symmetric refit was refused: " + implausible_calibration(r1.calibration.matrix);
  }
  if (!found) return keep_none(failure);
  r1.calibration.phi_none_nT2 = r0.phi_nT2;
  r1.calibration.phi_symmetric_nT2 = phi_symmetric;
  r1.calibration.selection_statistic = statistic;
  r1.calibration.selection_threshold = threshold;
  r1.calibration.chosen_by = fmt::format(
      "default rule: symmetric, preferred by the Bayesian information criterion: 3N ln(Phi_none/Phi_symmetric) = "
      "{:.4g} > 6 ln(3N) = {:.4g} (S eliminated at the none minimum; sigma {:.1f} nT with none, {:.1f} nT refitted)",
      statistic, threshold, r0.sigma_nT, r1.sigma_nT);
  return r1;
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
