// The 16 degrees of freedom of a fit: names, units, packing, fixing, and the physical domain of
// the inertia ratios.
//
// Order and units are those of `ModelParameterIndex` (measurement_model.hpp): θ1..3 (rad, a
// body-frame rotation vector about a reference quaternion, Q = Q_ref ∘ exp(θ)), ω1..3 (rad/s,
// body frame B), p1..3 (seed units 0.1 g^-1/2 cm^1/2 s^-1), λ = I1/I3, μ = (I2 − I3)/I1
// (dimensionless), ε (rad/s², the torque over I_k about the torque axis k at t1), ε̇ (rad/s³, its
// rate of change: a torque ramp), γ, α, β (rad, device matrix A = Ry(α) Rz(β) Rx(γ)). ε exists
// only with a torque axis, ε̇ only with the axis and a torque rate (fit_torque_rate()): without
// them they are held at 0 and appear in no covariance, `parameter_order` or report (every fit
// without the options is the 14-parameter fit it always was).
//
// Inertia domain: with I3 = 1, I1 = λ, I2 = 1 + λμ, the moments are physical when all are
// positive and each is at most the sum of the other two. That is exactly
//   λ > 0,  −1 ≤ μ ≤ 1,  λ (1 − μ) ≤ 2   (1 + λμ ≥ 0 then follows),
// a box in μ plus one curved edge (a flat plate whose normal is x1).
#pragma once

#include <Eigen/Core>
#include <array>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "magrec/dynamics/measurement_model.hpp"

namespace magrec {

inline constexpr int kNumFitParameters = kNumModelParameters;  // 16

// Names used in reports, `--fix` and the covariance's `parameter_order`:
// theta1..3, omega1..3, p1..3, lambda, mu, epsilon, epsilon_rate, gamma, alpha, beta.
const std::array<std::string, kNumFitParameters>& fit_parameter_names();
// Units for reports: "rad", "rad/s", "0.1 g^-1/2 cm^1/2 s^-1" (seed units of p), "1", "rad/s^2",
// "rad/s^3".
const std::array<std::string, kNumFitParameters>& fit_parameter_units();
// Index of a name (exact, lower case), or -1.
int fit_parameter_index(std::string_view name);

// The 8 "model parameters" of the report's `parameters` object, in report order:
// lambda, mu, gamma, alpha, beta, p1, p2, p3 (and "epsilon", "epsilon_rate" after them when there
// is a torque axis, a rate).
const std::array<int, 8>& report_parameter_indices();

// Values of the 13 non-attitude degrees of freedom (θ entries are 0: the attitude lives in the
// quaternion) and back. The torque axis is not a degree of freedom: unpack leaves it as it is.
Eigen::Matrix<double, kNumFitParameters, 1> pack_parameters(const RotationalState& state,
                                                            const ModelParameters& params);
void unpack_parameters(const Eigen::Matrix<double, kNumFitParameters, 1>& x, RotationalState& state,
                       ModelParameters& params);  // θ entries ignored

// `state`, `params` moved by delta[c] along degree of freedom indices[c], in the fit's own
// coordinates: θ as Q ← Q ∘ exp(θ) (one rotation for the three together, the fit's attitude
// manifold), every other one added to its value.
void displace_parameters(const std::vector<int>& indices, const Eigen::VectorXd& delta, RotationalState& state,
                         ModelParameters& params);

// Which degrees of freedom are held fixed, and at what value (nullopt: at the initial value).
// Names accepted: any of fit_parameter_names() except theta*, and the groups
// "omega" (ω1..3), "p" (p1..3), "attitude" / "quaternion" (θ1..3, always at the initial value),
// "device" (γ, α, β), "inertia" (λ, μ). A value given for a group applies to every member.
// "epsilon", "epsilon_rate" are in no group (held anyway without a torque axis, fit_fixed_mask()). The dipole
// may be named in SI, m1..m3 and the group "m" [A m²]: the same parameters as p1..p3, whose values
// fixed_in_model_units() (physical_units.hpp) converts with the inertia; apply() refuses them.
struct FixedParameters {
  std::map<std::string, std::optional<double>> by_name;

  // Which of the 16 are fixed; throws InputError (field "fix") for an unknown name or a value
  // given for the attitude.
  std::array<bool, kNumFitParameters> mask() const;
  // Writes the fixed values into `state`/`params` (entries with a value only).
  void apply(RotationalState& state, ModelParameters& params) const;
  // Parses "lambda=1.2,alpha=0,omega" (comma separated; a bare name means "at the initial
  // value"). Throws InputError naming `source` and the bad item.
  static FixedParameters parse(std::string_view text, std::string_view source = "--fix");
};

// m, m1, m2, m3: the names of FixedParameters that hold a dipole in A m².
bool is_si_dipole_name(std::string_view name);

// The torque axis of a fit (ModelParameters::torque_axis): `requested` (FitOptions::torque_axis)
// when 1..3, else the initial parameters' own (0: none). InputError (naming `source`) for an axis
// outside 0..3, or when both are given, differ, and the initial ε is not 0 (it is about the other
// axis).
int fit_torque_axis(int requested, const ModelParameters& initial, std::string_view source = "torque_axis");
// Whether a fit estimates the torque's rate ε̇: `requested` (FitOptions::torque_rate), or the initial
// values have a torque with a non-zero rate. InputError (naming `source`) without a torque axis.
bool fit_torque_rate(bool requested, int torque_axis, const ModelParameters& initial,
                     std::string_view source = "torque_rate");
// The degrees of freedom a fit holds: `fixed.mask()`, ε̇ without `torque_rate`, and ε, ε̇ when
// `torque_axis` is 0. InputError when ε or ε̇ is given a non-zero value without a torque axis.
std::array<bool, kNumFitParameters> fit_fixed_mask(const FixedParameters& fixed, int torque_axis, bool torque_rate);
// Gives a fit's start `params` (fixed values applied) the fit's torque axis `torque_axis`: ε and
// ε̇ are set to 0 without an axis, and each when the axis is new to the initial values
// (`initial_axis`) and `fixed` holds no value for it. InputError for a non-finite ε or ε̇.
void start_torque_axis(ModelParameters& params, int torque_axis, int initial_axis, const FixedParameters& fixed);

// The inertia domain described above.
bool inertia_ratios_physical(double lambda, double mu);
// The nearest point (in a simple clamp sense) strictly inside the domain, for initial values.
void clamp_inertia_ratios(double& lambda, double& mu);
// The physical μ for a given λ, [max(−1, 1 − 2/λ, −1/λ), 1], and the physical λ for a given μ,
// (0, min(2/(1 − μ), −1/μ if μ < 0)] (as {lo, hi}; lo > hi when there is none).
std::pair<double, double> physical_mu_range(double lambda);
std::pair<double, double> physical_lambda_range(double mu);
// The range of λ a user may fix: beyond it the body is a needle or a plate to 1e-3.
inline constexpr double kLambdaMin = 1e-3, kLambdaMax = 1e3;
// Refuses impossible fixed values (no clamping): λ outside [kLambdaMin, kLambdaMax], μ outside
// [−1, 1], or a (λ, μ) pair outside the domain. InputError names `source` (e.g. "--fix") and the
// parameter.
void check_fixed_values(const FixedParameters& fixed, std::string_view source);
// The fixed values written over `params` (the initial values of an --initial file) must leave a
// physical (λ, μ): InputError naming `source` and both values otherwise.
void check_fixed_with_initial(const FixedParameters& fixed, const ModelParameters& params, std::string_view source);
// Without an initial-values file a bare name (fixed "at the initial value") has no value to be
// held at: InputError naming `source` and the names, asking for NAME=VALUE or --initial.
void require_fixed_values(const FixedParameters& fixed, std::string_view source);
// The (λ, μ) starting points of a search: `grid` when neither is fixed, the one point when both
// are, else five points spread over the physical range of the free one given the fixed one.
std::vector<std::pair<double, double>> lambda_mu_grid_given_fixed(std::optional<double> lambda,
                                                                  std::optional<double> mu,
                                                                  const std::vector<std::pair<double, double>>& grid);
// Principal moments (I1, I2, I3) with I3 = 1.
Eigen::Vector3d principal_moments(double lambda, double mu);

}  // namespace magrec
