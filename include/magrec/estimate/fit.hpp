// fit(): the local least-squares fit of docs/design.md §3 from a given initial guess, and its formal
// errors.
//
// Minimises the seed's functional Φ (bias eliminated exactly, bias_projection.hpp) over the free
// subset of the 15 degrees of freedom with Ceres' trust-region Levenberg–Marquardt (dense QR),
// using the model's analytic Jacobian. The attitude is a unit 4-vector on a manifold whose
// increment is a body-frame rotation vector applied on the right, Q ⊕ δθ = Q ∘ exp(δθ) (the
// convention of the Jacobian's θ columns), so |Q| = 1 exactly and the θ columns are always taken
// at δθ = 0 about the current Q. λ and μ stay physical (parameters.hpp): μ ∈ [−1, 1] and λ ≥ 1e-3
// are box bounds, λ(1 − μ) ≤ 2 is enforced by rejecting any trial step that leaves the domain.
//
// A robust loss (off by default) is applied per measurement time to s_n = |r_n|²/scale² by
// iteratively reweighted least squares: each pass is the weighted least-squares problem with the
// bias eliminated in the weighted sense; weights w_n = ρ'(s_n) (Huber: min(1, 1/√s), Cauchy:
// 1/(1+s)) are updated until they settle.
//
// Formal errors at the minimum (covariance.hpp): σ² = Φ/(3N − k), k = free parameters + 3 biases,
// covariance σ²(JᵀJ)⁻¹ of the bias-projected Jacobian of the free parameters, the bias estimate
// Δ = mean residual with Cov Δ = σ²/N I + J̄ Cov J̄ᵀ (J̄ = per-component mean Jacobian rows).
//
// With a calibration S and/or a bias drift (FitOptions::calibration, bias_drift) the bias
// generalises to the linear terms of linear_terms.hpp: Φ is the residual projected onto the
// complement of their span, k counts them all, J is the projected Jacobian P⊥ W^½ S ∂ĝ/∂x
// (Kaufman's form) and the linear terms get Cov c = σ² (X̃ᵀX̃)⁻¹ + B Cov Bᵀ, Cov(c, x) = −B Cov.
//
// Units: h in nT (device frame D), times in s since t1, the 16 parameters as in parameters.hpp
// (ε free only with a torque axis, FitOptions::torque_axis; ε̇ with it and FitOptions::torque_rate).
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "magrec/estimate/forward_model.hpp"
#include "magrec/estimate/gyro_fusion.hpp"
#include "magrec/estimate/linear_terms.hpp"
#include "magrec/estimate/parameter_prior.hpp"
#include "magrec/estimate/parameters.hpp"

namespace magrec {

enum class RobustLoss { kNone, kHuber, kCauchy };

struct FitOptions {
  FixedParameters fixed;     // held constant (at the given value, or at the initial value)
  int max_iterations = 200;  // trust-region iterations; 0: evaluate at the initial values only
  RobustLoss robust_loss = RobustLoss::kNone;
  double robust_scale_nT = 0.0;        // scale of the robust loss; 0: automatic (3 robust σ of the plain fit)
  int max_reweightings = 30;           // robust loss: IRLS passes at most
  double function_tolerance = 1e-10;   // Ceres: relative decrease of Φ
  double parameter_tolerance = 1e-10;  // Ceres: relative step size
  double gradient_tolerance = 1e-16;   // Ceres: max-norm of the projected gradient
  double rank_tolerance = 1e-9;        // covariance: relative singular value taken as zero
  double correlation_warning = 0.99;   // |correlation| above this gives a warning
  bool compute_covariance = true;      // false: skip the statistics (global search internals)
  // With λ and μ both free, solve in k1 = μ, k3 = λ(1 − μ) − 1 (a box domain, a straight valley for
  // near-axisymmetric bodies; docs/estimation.md §2); false: in (λ, μ).
  bool inertia_in_k1_k3 = true;
  bool solver_progress_to_stdout = false;  // Ceres' per-iteration table (debugging)
  // The first solve runs on the model with integration tolerances this much looser
  // (ForwardModel::loosened), then on the model from its minimum (Ceres' function-tolerance test
  // there predicted from the Jacobian, not spent on a trial step): iterations at a fraction of the
  // cost, the same answer. ≤ 1: none.
  double coarse_tolerance_factor = 1e4;
  // Magnetometer calibration h = S A h° + Δ (+ Δ' t): the linear terms eliminated with the bias
  // (linear_terms.hpp). With kFull the device angles γ, α, β are held at their initial values
  // (S then absorbs A). `held_linear_terms`: terms held at a value (profile likelihoods).
  Calibration calibration = Calibration::kNone;
  bool bias_drift = false;  // estimate a linear drift Δ' of the bias [nT/s]
  std::map<std::string, double> held_linear_terms;
  // Series the bias follows linearly (linear_terms.hpp), one value per measurement time of the fit;
  // their per-axis coefficients are eliminated with the bias.
  std::vector<BiasRegressor> bias_regressors;
  // A constant body-frame torque about principal axis 1, 2 or 3: its ε = M_k / I_k [rad/s²] is
  // estimated (free unless `fixed` names it). 0: the initial guess's axis (parameters.torque_axis;
  // none by default, and then ε is held at 0 and absent from the covariance). fit_torque_axis().
  int torque_axis = 0;
  // With the torque axis, also estimate the torque's rate of change ε̇ [rad/s³]: ε(t) = ε + ε̇ t,
  // t since t1 (the first measurement). Also on when the initial guess has a non-zero rate.
  // fit_torque_rate().
  bool torque_rate = false;
  // Gaussian priors on free parameters (parameter_prior.hpp), weighed against the data with the
  // fit's own residual σ; a prior on a held parameter is refused.
  std::vector<ParameterPrior> priors;
  // An onboard gyro's rates as data beside the magnetometer (gyro_fusion.hpp), on the same t1 as
  // the model; null: the magnetometer alone. Its weight σ_m/σ_g is iterated with the residuals.
  std::shared_ptr<const GyroData> gyro;
};

// The linear terms of a fit: the calibration matrix S, bias and drift with their covariance, and
// their covariance with the free model parameters (the joint Gauss–Newton covariance of
// [model parameters, linear terms], docs/estimation.md).
struct CalibrationResult {
  Calibration mode = Calibration::kNone;
  bool bias_drift = false;
  std::string chosen_by;   // why this mode (set by fit_choosing_calibration or the caller)
  std::string constraint;  // what the mode imposes on the model parameters (empty: nothing)
  Eigen::Matrix3d matrix = Eigen::Matrix3d::Identity();  // S (dimensionless), device frame
  Eigen::Matrix3d matrix_sigma;                          // NaN for entries not estimated
  Eigen::Vector3d drift_nT_s = Eigen::Vector3d::Zero();  // Δ' [nT/s] (zero without drift)
  Eigen::Vector3d drift_sigma_nT_s;                      // NaN without drift
  // The bias regressors (name, unit of the series), in term order: their coefficients are the
  // terms <name>_1..3 [nT per unit], after the bias and the drift.
  std::vector<std::pair<std::string, std::string>> regressors;
  std::vector<std::string> terms;               // linear_term_names(), held ones included
  std::vector<bool> held;                       // per term
  Eigen::VectorXd value, sigma;                 // per term (S entries as S, bias nT, drift nT/s)
  Eigen::MatrixXd covariance;                   // terms x terms (NaN rows for held / undetermined)
  Eigen::MatrixXd correlation;                  // terms x terms
  Eigen::MatrixXd covariance_with_parameters;   // terms x num_free (columns: parameter_order)
  Eigen::MatrixXd correlation_with_parameters;  // terms x num_free
  // The default rule's figures (NaN unless fit_choosing_calibration decided).
  double phi_none_nT2 = std::numeric_limits<double>::quiet_NaN();
  double phi_symmetric_nT2 = std::numeric_limits<double>::quiet_NaN();
  double selection_statistic = std::numeric_limits<double>::quiet_NaN();
  double selection_threshold = std::numeric_limits<double>::quiet_NaN();
};

struct InitialGuess {
  RotationalState state;  // at t1: ω [rad/s, B], Q (B -> TEME, scalar first; normalised here)
  ModelParameters parameters;
};

struct FitResult {
  UtcInstant t1, tN;              // first and last measurement
  int N = 0;                      // number of measurement times
  RotationalState initial_state;  // at t1
  ModelParameters parameters;
  std::array<bool, kNumFitParameters> free{};         // in ModelParameterIndex order
  std::array<double, kNumFitParameters> value{};      // θ entries 0 (the attitude is in the quaternion)
  std::array<double, kNumFitParameters> sigma{};      // NaN when fixed or not determined
  Eigen::Vector3d bias_nT = Eigen::Vector3d::Zero();  // Δ, device frame
  Eigen::Vector3d bias_sigma_nT = Eigen::Vector3d::Zero();
  double phi_nT2 = 0.0;             // Φ at the solution (weighted Φ with a robust loss)
  double sigma_nT = 0.0;            // √(Φ / degrees_of_freedom)
  int num_free = 0;                 // free model parameters (without the linear terms)
  double degrees_of_freedom = 0.0;  // 3N − num_free − free linear terms (3 Σw − ... with a robust loss)
  bool converged = false;
  int iterations = 0;
  std::string termination;                   // the solver's message
  std::vector<int> free_indices;             // ModelParameterIndex of each covariance row
  std::vector<std::string> parameter_order;  // their names
  Eigen::MatrixXd covariance;                // num_free x num_free, units of the parameters
  Eigen::MatrixXd correlation;
  Eigen::VectorXd singular_values;  // of the column-scaled projected Jacobian
  double condition_number = 0.0;
  std::vector<std::string> warnings;
  CalibrationResult calibration;  // S, drift and the linear terms' statistics
  Eigen::Matrix3Xd h_model_nT;    // ĥ = S A h° + Δ' t at every time (no constant bias Δ), D
  Eigen::Matrix3Xd residual_nT;   // h − ĥ − Δ
  Eigen::VectorXd weights;        // robust-loss weights per time (all 1 without)
  double robust_scale_nT = 0.0;   // the robust loss's scale in force (0 without a robust loss)
  // With priors: the covariance, σ's and singular values above are the posterior's (data and
  // priors); this holds the priors, the data's own σ's and the agreement test. Φ and σ_nT are the
  // data's alone.
  PriorSummary prior;
  // With FitOptions::gyro: the gyro's σ, weight, bias and residuals; the covariance above is then
  // that of both sensors.
  GyroFusionResult gyro;
};

// Fits from `initial`. `h_measured_nT` is 3 x N for the model's N times. Throws InputError for
// non-finite data, a size mismatch, too few points for the free parameters or bad options;
// NumericalError if the model cannot be evaluated at the initial values. A fit stopped by the
// iteration limit returns with converged = false.
FitResult fit(const ForwardModel& model, const Eigen::Matrix3Xd& h_measured_nT, const InitialGuess& initial,
              const FitOptions& options = {});
FitResult fit(const MeasurementModel& model, const Eigen::Matrix3Xd& h_measured_nT, const InitialGuess& initial,
              const FitOptions& options = {});

// The default choice of the calibration (docs/estimation.md): fits with `options.calibration`
// = none; when 3N ≥ 10 (free parameters + linear terms of symmetric) it eliminates a symmetric S
// at that minimum (no refit) and, when 3N ln(Φ_none/Φ_symmetric) > 6 ln(3N) (the Bayesian
// information criterion; with a robust loss 3N is 3 Σ w_n), refits with symmetric from there and
// keeps that fit (given 4 × max_iterations more when it stops at the cap on its way to a plausible S) if it converged
// and its S is plausible (implausible_calibration). `calibration.chosen_by` says which and why; the rule's figures are
// in `calibration` (phi_symmetric_nT2: at the none minimum). A magnetometer's calibration is a small correction: the
// eigenvalues of S's symmetric part within [0.5, 1.5] (no reflection, no axis gain off by a factor of 2). Outside, a
// fit is not describing a sensor but compensating a wrong motion (measured: a wrong minimum of trust case (a) reached
// the noise with S11 = −0.97). Returns the plain-language reason when not plausible, else "".
std::string implausible_calibration(const Eigen::Matrix3d& s);

// A symmetric (or diagonal) S with exactly two negative eigenvalues is a magnetometer's
// calibration after a 180° turn R of the device axes: with S = V diag(s) Vᵀ, R = V diag(sign s) Vᵀ
// is a proper rotation commuting with S, and S A = |S| (R A) with |S| = V diag(|s|) Vᵀ. The same
// motion and measurements (the same Φ), with the device matrix turned by R and a calibration near
// I: the start of `r` with A' = R A, or nullopt when S is not of that kind or A was held. (One or
// three negative eigenvalues make det S < 0, a mirror image: no rotation gives that.)
std::optional<InitialGuess> turned_device_start(const FitResult& r);

FitResult fit_choosing_calibration(const ForwardModel& model, const Eigen::Matrix3Xd& h_measured_nT,
                                   const InitialGuess& initial, const FitOptions& options = {});
FitResult fit_choosing_calibration(const MeasurementModel& model, const Eigen::Matrix3Xd& h_measured_nT,
                                   const InitialGuess& initial, const FitOptions& options = {});

// Φ (bias eliminated, unit weights) at given values, without fitting.
double functional_phi(const ForwardModel& model, const Eigen::Matrix3Xd& h_measured_nT, const InitialGuess& at);

// Index range [begin, end) of the times inside [from, to] (either may be omitted).
struct IndexRange {
  std::size_t begin = 0, end = 0;
};
IndexRange select_interval(const std::vector<UtcInstant>& times, const UtcInstant* from, const UtcInstant* to);

}  // namespace magrec
