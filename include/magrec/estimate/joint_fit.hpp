// joint_fit(): one least-squares problem over K sessions of one satellite, with a named set of
// parameters shared by all sessions (any of λ, μ, γ, α, β, p1..p3, and the magnetometer's
// calibration S) and everything else each session's own: its initial state (θ, ω at its t1), the
// parameters not shared, and its linear terms (bias, and calibration / drift / bias regressors when
// asked), eliminated per session by projection exactly as fit() does (linear_terms.hpp). A shared
// calibration cannot be eliminated session by session: its S entries are solved for as shared
// parameters (the model S ĝ is linear in them), the bias and the rest still eliminated per session.
// Φ = Σ_k Φ_k, each Φ_k the seed's functional of session k.
//
// Structure: one Ceres residual block per session (its 3N_k projected residuals, the cost of
// fit()), on the session's own parameter blocks and the shared ones, so the Jacobian is
// block-sparse (an "arrow": each session's rows touch its own columns, 9 with the default sharing,
// and the shared ones) and the normal equations are solved by sparse Cholesky; the sessions' integrations with
// sensitivities, the cost of an iteration, run in parallel before each evaluation
// (FitOptions::threads), each session writing only its own slot: the result is bit-identical for
// any number of threads. Cost per iteration grows linearly in K (docs/performance.md). A
// JointSessionPredictor (joint_predictor.hpp) may do those integrations elsewhere instead, e.g.
// on MPI ranks (`mpirun magrec batch --joint`), with the same bit-identical result.
//
// Formal errors as fit() (docs/estimation.md §3): σ² = Φ/(3N_total − k), k = all free parameters
// (shared + every session's own) + every session's linear terms; covariance σ²(JᵀJ)⁻¹ of the
// joint projected Jacobian, computed from the sessions' QR-compressed blocks (JᵀJ = Σ R_kᵀR_k,
// with the column scaling, rank and condition analysis of covariance.hpp). Per session, the
// marginal covariance of its parameters (shared and own) and its linear terms' covariance follow
// as in fit().
//
// Units: h in nT (device frame D), times in s since each session's t1, parameters as
// parameters.hpp (attitude columns: body-frame rotation vector about the session's quaternion).
#pragma once

#include <Eigen/Core>
#include <map>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "magrec/estimate/fit.hpp"
#include "magrec/estimate/forward_model.hpp"
#include "magrec/estimate/joint_predictor.hpp"

namespace magrec {

// One session of a joint fit.
struct JointSession {
  std::string id;                              // unique; empty: "s<k>" (1-based position)
  std::shared_ptr<const ForwardModel> model;   // its measurement model (times, environment)
  Eigen::Matrix3Xd h_measured_nT;              // 3 x N_k readings (D)
  InitialGuess initial;                        // start of its own parameters (e.g. its own fit)
  FixedParameters fixed;                       // its own parameters held (not a shared name)
  std::vector<BiasRegressor> bias_regressors;  // its bias regressors (one value per measurement time)
};

enum class JointLinearSolver {
  kSparseNormalCholesky,  // sparse Cholesky of the arrow-shaped normal matrix: linear in K (default)
  kDenseQr,               // dense QR of the whole Jacobian: O(K³) per iteration; for checks and K = 1
};

struct JointFitOptions {
  // Shared parameter names: lambda mu gamma alpha beta p1 p2 p3, or the groups "inertia" (λ, μ),
  // "device" (γ, α, β), "p" (p1..p3), and "calibration" (the S of fit.calibration, which must then
  // not be none; it starts at S = I). Not shareable: the attitude and ω (each session's initial
  // state), the torque ε and the bias terms.
  std::vector<std::string> shared = {"lambda", "mu", "gamma", "alpha", "beta"};
  // Start values of shared parameters; a shared parameter not named here starts at the median of
  // the sessions' initial values (moved inside the physical domain for λ, μ). A shared
  // calibration's entries (S11, S12, ...: values of S) start at S = I unless given here.
  std::map<std::string, double> shared_initial;
  // Tolerances, iteration limit, `fixed` (held in every session; a shared name holds the shared
  // value at its start value or the value given), calibration and bias_drift (each session's own
  // linear terms, or the shared one), rank_tolerance, correlation_warning and inertia_in_k1_k3 (used
  // when λ and μ are both shared or both own). A robust loss is not supported, and bias regressors
  // are given per session (JointSession::bias_regressors): both InputError here.
  FitOptions fit;
  int threads = 2;  // sessions evaluated in parallel (the result does not depend on it)
  // Null: the sessions' integrations before each evaluation run here, on `threads` threads. Set:
  // it does them (e.g. over MPI ranks); the statistics at the solution still run here.
  std::shared_ptr<JointSessionPredictor> predictor;
  JointLinearSolver linear_solver = JointLinearSolver::kSparseNormalCholesky;
};

struct JointFitResult {
  // The shared parameters in ModelParameterIndex order (whatever the order of `shared`).
  std::vector<int> shared_indices;
  std::vector<std::string> shared_names;
  std::vector<bool> shared_free;  // false: held (options.fit.fixed)
  Eigen::VectorXd shared_value;   // units of parameters.hpp
  Eigen::VectorXd shared_sigma;   // NaN when held or not determined
  // The shared calibration (kNone when not shared): its entries' names (S11, S12, ...), values
  // (entries of S, dimensionless) and σ's; each session's calibration block holds S too.
  Calibration shared_calibration = Calibration::kNone;
  std::vector<std::string> calibration_names;
  Eigen::VectorXd calibration_value, calibration_sigma;
  // Per session, in input order: its values (shared ones included), σ's from the joint covariance,
  // its marginal covariance over its free parameters (shared, then own, in ModelParameterIndex
  // order as fit()'s free_indices), bias and linear terms with their covariance, residuals and
  // model, Φ_k, and degrees_of_freedom / sigma_nT of that session: 3N_k − its own free parameters
  // − its linear terms − its share 3N_k/3N_total of the shared free ones (the sessions' degrees of
  // freedom add up to the total; σ_nT per session = √(Φ_k / that)).
  std::vector<FitResult> sessions;
  std::vector<std::string> session_ids;
  // Rows of the full covariance: the free shared parameters ("lambda"), the shared calibration's
  // entries ("S11"), then each session's free own parameters ("<id>.omega1", "<id>.theta1", ...),
  // sessions in input order.
  std::vector<std::string> parameter_order;
  std::vector<int> parameter_session;  // -1 for a shared parameter, else the session's index
  std::vector<int> parameter_index;    // ModelParameterIndex; -1 for a calibration entry
  Eigen::MatrixXd covariance;          // num_free x num_free, units of the parameters
  Eigen::MatrixXd correlation;
  Eigen::VectorXd singular_values;  // of the column-scaled joint Jacobian
  double condition_number = 0.0;
  int N_total = 0;                  // measurement times over all sessions
  int num_free = 0;                 // free parameters (shared + own), without linear terms
  double phi_nT2 = 0.0;             // Σ Φ_k
  double degrees_of_freedom = 0.0;  // 3 N_total − num_free − Σ linear terms
  double sigma_nT = 0.0;            // √(Φ / degrees_of_freedom)
  bool converged = false;
  int iterations = 0;
  std::string termination;
  std::vector<std::string> warnings;  // convergence, shared parameters undetermined or correlated,
                                      // condition number; per-session ones are in sessions[k]
};

// Parses "lambda,mu,device,calibration": the ModelParameterIndex values (sorted, unique) and
// whether the calibration is shared. Throws InputError naming `source` for an unknown or
// non-shareable name.
struct SharedParameters {
  std::vector<int> indices;
  bool calibration = false;
};
SharedParameters parse_shared_parameters(std::string_view text, std::string_view source = "--joint");

// Fits the sessions jointly. Throws InputError for no session, a duplicate id, a session whose
// measurements do not match its model, a shared name that is also fixed per session, too few
// measurements, a shared calibration without a mode or with an S entry held, a regressor of the
// wrong length, or a robust loss; NumericalError if the model cannot be evaluated at the start.
JointFitResult joint_fit(const std::vector<JointSession>& sessions, const JointFitOptions& options = {});

// The joint problem at its start values (as joint_fit() would begin), for tests of the Jacobian
// and for small problems only (the Jacobian is dense, 3N_total x num_free): the stacked
// bias-projected residuals (sessions in order, 3N_k rows each, measured − model) and their
// Jacobian with respect to the free parameters in `parameter_order` (attitude: body-frame
// rotation vector about the session's quaternion, applied on the right).
struct JointEvaluation {
  Eigen::VectorXd residual_nT;
  Eigen::MatrixXd jacobian;
  std::vector<std::string> parameter_order;
};
JointEvaluation evaluate_joint_problem(const std::vector<JointSession>& sessions, const JointFitOptions& options = {});

}  // namespace magrec
