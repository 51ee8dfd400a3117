// Names, units, packing and fixing of the 16 fit degrees of freedom; the torque axis of a fit; the
// inertia-ratio domain. Units as in parameters.hpp (rad, rad/s, seed units of p, dimensionless λ
// and μ, rad/s² for ε, rad/s³ for ε̇).
#include "magrec/estimate/parameters.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <limits>
#include <string>

#include <fmt/format.h>

#include "magrec/core/error.hpp"
#include "magrec/core/text.hpp"
#include "magrec/frames/rotations.hpp"

namespace magrec {

const std::array<std::string, kNumFitParameters>& fit_parameter_names() {
  static const std::array<std::string, kNumFitParameters> names = {
      "theta1", "theta2", "theta3", "omega1",  "omega2",       "omega3", "p1",    "p2",
      "p3",     "lambda", "mu",     "epsilon", "epsilon_rate", "gamma",  "alpha", "beta"};
  return names;
}

const std::array<std::string, kNumFitParameters>& fit_parameter_units() {
  static const std::string p_unit = "0.1 g^-1/2 cm^1/2 s^-1";
  static const std::array<std::string, kNumFitParameters> units = {
      "rad",  "rad", "rad", "rad/s",   "rad/s",   "rad/s", p_unit, p_unit,
      p_unit, "1",   "1",   "rad/s^2", "rad/s^3", "rad",   "rad",  "rad"};
  return units;
}

int fit_parameter_index(std::string_view name) {
  const auto& names = fit_parameter_names();
  for (int i = 0; i < kNumFitParameters; ++i) {
    if (names[static_cast<std::size_t>(i)] == name) return i;
  }
  return -1;
}

const std::array<int, 8>& report_parameter_indices() {
  static const std::array<int, 8> order = {kLambda, kMu, kGamma, kAlpha, kBeta, kP1, kP2, kP3};
  return order;
}

Eigen::Matrix<double, kNumFitParameters, 1> pack_parameters(const RotationalState& state,
                                                            const ModelParameters& params) {
  Eigen::Matrix<double, kNumFitParameters, 1> x;
  x.setZero();
  x.segment<3>(kOmega1) = state.omega_body_rad_s;
  x.segment<3>(kP1) = params.p_seed;
  x[kLambda] = params.lambda;
  x[kMu] = params.mu;
  x[kEpsilon] = params.epsilon_rad_s2;
  x[kEpsilonRate] = params.epsilon_rate_rad_s3;
  x[kGamma] = params.gamma_rad;
  x[kAlpha] = params.alpha_rad;
  x[kBeta] = params.beta_rad;
  return x;
}

void unpack_parameters(const Eigen::Matrix<double, kNumFitParameters, 1>& x, RotationalState& state,
                       ModelParameters& params) {
  state.omega_body_rad_s = x.segment<3>(kOmega1);
  params.p_seed = x.segment<3>(kP1);
  params.lambda = x[kLambda];
  params.mu = x[kMu];
  params.epsilon_rad_s2 = x[kEpsilon];
  params.epsilon_rate_rad_s3 = x[kEpsilonRate];
  params.gamma_rad = x[kGamma];
  params.alpha_rad = x[kAlpha];
  params.beta_rad = x[kBeta];
}

void displace_parameters(const std::vector<int>& indices, const Eigen::VectorXd& delta, RotationalState& state,
                         ModelParameters& params) {
  Eigen::Matrix<double, kNumFitParameters, 1> x = pack_parameters(state, params);
  Eigen::Vector3d dtheta = Eigen::Vector3d::Zero();
  for (std::size_t c = 0; c < indices.size(); ++c) {
    const int j = indices[c];
    const double d = delta[static_cast<Eigen::Index>(c)];
    if (j < 3) dtheta[j] = d;
    else x[j] += d;
  }
  unpack_parameters(x, state, params);
  state.q_body_to_teme = quaternion_multiply(state.q_body_to_teme, quaternion_from_rotation_vector(dtheta));
}

namespace {

// The member indices of a name or group; empty if unknown.
std::vector<int> members_of(const std::string& name) {
  if (name == "omega") return {kOmega1, kOmega2, kOmega3};
  if (name == "p" || name == "m") return {kP1, kP2, kP3};
  if (name == "m1" || name == "m2" || name == "m3") return {kP1 + (name[1] - '1')};
  if (name == "attitude" || name == "quaternion") return {kTheta1, kTheta2, kTheta3};
  if (name == "device") return {kGamma, kAlpha, kBeta};
  if (name == "inertia") return {kLambda, kMu};
  const int index = fit_parameter_index(name);
  if (index < 0 || index <= kTheta3) return {};
  return {index};
}

}  // namespace

bool is_si_dipole_name(std::string_view name) { return name == "m" || name == "m1" || name == "m2" || name == "m3"; }

std::array<bool, kNumFitParameters> FixedParameters::mask() const {
  std::array<bool, kNumFitParameters> fixed{};
  for (const auto& [name, value] : by_name) {
    const auto members = members_of(name);
    if (members.empty()) {
      throw InputError(
          InputLocation{"", 0, "fix"},
          "unknown parameter '" + name +
              "' (expected lambda, mu, epsilon, epsilon_rate, gamma, alpha, beta, p1, p2, p3, p, omega1, omega2, "
              "omega3, omega, device, inertia, attitude, or the dipole in SI m1, m2, m3, m)");
    }
    if (members.front() == kTheta1 && value.has_value()) {
      throw InputError(InputLocation{"", 0, "fix"},
                       "the attitude can only be fixed at its initial value (write 'attitude' without '=')");
    }
    for (int m : members) fixed[static_cast<std::size_t>(m)] = true;
  }
  return fixed;
}

void FixedParameters::apply(RotationalState& state, ModelParameters& params) const {
  (void)mask();  // validates
  auto x = pack_parameters(state, params);
  for (const auto& [name, value] : by_name) {
    if (!value.has_value()) continue;
    if (is_si_dipole_name(name))
      throw InputError(InputLocation{"", 0, name},
                       "is a dipole in A m^2: it needs the moment of inertia I1 (--inertia-kg-m2) to be converted");
    for (int m : members_of(name)) x[m] = *value;
  }
  unpack_parameters(x, state, params);
}

FixedParameters FixedParameters::parse(std::string_view text, std::string_view source) {
  FixedParameters result;
  std::size_t start = 0;
  while (start <= text.size()) {
    std::size_t comma = text.find(',', start);
    if (comma == std::string_view::npos) comma = text.size();
    const std::string item(trim(text.substr(start, comma - start)));
    start = comma + 1;
    if (item.empty()) {
      if (comma == text.size()) break;
      continue;
    }
    const std::size_t eq = item.find('=');
    const std::string name = to_lower(trim(std::string_view(item).substr(0, eq)));
    std::optional<double> value;
    if (eq != std::string::npos) {
      const std::string number(trim(std::string_view(item).substr(eq + 1)));
      value = parse_finite_double(number);
      if (!value)
        throw InputError(InputLocation{std::string(source), 0, name}, "not a finite number: '" + number + "'");
    }
    if (members_of(name).empty()) {
      throw InputError(InputLocation{std::string(source), 0, "fix"}, "unknown parameter '" + name + "'");
    }
    // A parameter named twice (directly or through a group) is a contradiction, not "the last wins".
    for (const auto& [other, other_value] : result.by_name) {
      const auto a = members_of(name), b = members_of(other);
      if (std::any_of(a.begin(), a.end(), [&](int m) { return std::find(b.begin(), b.end(), m) != b.end(); }))
        throw InputError(InputLocation{std::string(source), 0, name},
                         other == name ? "'" + name + "' is given twice"
                                       : "'" + name + "' is given twice (also through '" + other + "')");
    }
    result.by_name[name] = value;
    if (comma == text.size()) break;
  }
  (void)result.mask();
  return result;
}

int fit_torque_axis(int requested, const ModelParameters& initial, std::string_view source) {
  const std::string src(source);
  if (requested < 0 || requested > 3)
    throw InputError(InputLocation{src, 0, "torque_axis"},
                     fmt::format("{} is not a body axis: give 1, 2 or 3 (0: no constant torque)", requested));
  if (initial.torque_axis < 0 || initial.torque_axis > 3)
    throw InputError(InputLocation{src, 0, "torque_axis"},
                     fmt::format("the initial values' torque axis {} is not 1, 2 or 3", initial.torque_axis));
  if (requested == 0) return initial.torque_axis;
  if (initial.torque_axis != 0 && initial.torque_axis != requested && initial.epsilon_rad_s2 != 0.0)
    throw InputError(
        InputLocation{src, 0, "torque_axis"},
        fmt::format(
            "torque axis {} requested, but the initial values have epsilon = {:.6g} rad/s^2 about "
            "axis {}: give the same axis (or none, to keep the file's), or remove parameters.epsilon from the file",
            requested, initial.epsilon_rad_s2, initial.torque_axis));
  return requested;
}

bool fit_torque_rate(bool requested, int torque_axis, const ModelParameters& initial, std::string_view source) {
  const bool rate = requested || (initial.torque_axis != 0 && initial.epsilon_rate_rad_s3 != 0.0);
  if (rate && torque_axis == 0)
    throw InputError(
        InputLocation{std::string(source), 0, "torque_rate"},
        "a torque rate (epsilon_rate) needs a torque axis (--torque-axis 1|2|3, FIT.toml fit.torque_axis)");
  return rate;
}

std::array<bool, kNumFitParameters> fit_fixed_mask(const FixedParameters& fixed, int torque_axis, bool torque_rate) {
  std::array<bool, kNumFitParameters> mask = fixed.mask();
  if (!torque_rate) mask[kEpsilonRate] = true;
  if (torque_axis != 0) return mask;
  mask[kEpsilon] = true;
  mask[kEpsilonRate] = true;
  for (const char* name : {"epsilon", "epsilon_rate"}) {
    if (const auto it = fixed.by_name.find(name); it != fixed.by_name.end() && it->second && *it->second != 0.0)
      throw InputError(InputLocation{"", 0, name},
                       fmt::format("{} = {:g} {} needs a torque axis (--torque-axis 1|2|3, FIT.toml fit.torque_axis)",
                                   name, *it->second, std::string_view(name) == "epsilon" ? "rad/s^2" : "rad/s^3"));
  }
  return mask;
}

void start_torque_axis(ModelParameters& params, int torque_axis, int initial_axis, const FixedParameters& fixed) {
  const auto held_at_value = [&](const char* name) {
    const auto held = fixed.by_name.find(name);
    return held != fixed.by_name.end() && held->second.has_value();
  };
  params.torque_axis = torque_axis;
  if (torque_axis == 0 || (initial_axis != torque_axis && !held_at_value("epsilon"))) params.epsilon_rad_s2 = 0.0;
  if (torque_axis == 0 || (initial_axis != torque_axis && !held_at_value("epsilon_rate")))
    params.epsilon_rate_rad_s3 = 0.0;
  if (!std::isfinite(params.epsilon_rad_s2) || !std::isfinite(params.epsilon_rate_rad_s3))
    throw InputError(InputLocation{"", 0, "epsilon"}, "the initial epsilon or epsilon_rate is not finite");
}

bool inertia_ratios_physical(double lambda, double mu) {
  return std::isfinite(lambda) && std::isfinite(mu) && lambda > 0.0 && mu >= -1.0 && mu <= 1.0 &&
         lambda * (1.0 - mu) <= 2.0 && 1.0 + lambda * mu > 0.0;
}

void clamp_inertia_ratios(double& lambda, double& mu) {
  constexpr double margin = 1e-6;
  if (!std::isfinite(lambda)) lambda = 1.0;
  if (!std::isfinite(mu)) mu = 0.0;
  lambda = std::max(lambda, 1e-3);
  mu = std::clamp(mu, -1.0 + margin, 1.0 - margin);
  if (lambda * (1.0 - mu) > 2.0 * (1.0 - margin)) lambda = 2.0 * (1.0 - margin) / (1.0 - mu);
  if (1.0 + lambda * mu <= margin) mu = (margin - 1.0) / lambda;
}

std::pair<double, double> physical_mu_range(double lambda) {
  if (!(lambda > 0.0) || !std::isfinite(lambda)) return {1.0, -1.0};
  return {std::max({-1.0, 1.0 - 2.0 / lambda, -1.0 / lambda}), 1.0};
}

std::pair<double, double> physical_lambda_range(double mu) {
  if (!(mu >= -1.0 && mu <= 1.0)) return {1.0, -1.0};
  double hi = mu < 1.0 ? 2.0 / (1.0 - mu) : std::numeric_limits<double>::infinity();
  if (mu < 0.0) hi = std::min(hi, -1.0 / mu);
  return {0.0, hi};
}

void check_fixed_values(const FixedParameters& fixed, std::string_view source) {
  std::optional<double> lambda, mu;
  for (const auto& [name, value] : fixed.by_name) {
    if (!value) continue;
    for (const int m : members_of(name)) {
      if (m == kLambda) lambda = *value;
      if (m == kMu) mu = *value;
    }
  }
  const std::string src(source);
  if (lambda && !(*lambda >= kLambdaMin && *lambda <= kLambdaMax))
    throw InputError(InputLocation{src, 0, "lambda"},
                     fmt::format("lambda = {:g} is not a physical inertia ratio: lambda = I1/I3 must lie in {} .. {}",
                                 *lambda, kLambdaMin, kLambdaMax));
  if (mu && !(*mu >= -1.0 && *mu <= 1.0))
    throw InputError(
        InputLocation{src, 0, "mu"},
        fmt::format("mu = {:g} is not a physical inertia ratio: mu = (I2 - I3)/I1 must lie in -1 .. 1", *mu));
  if (lambda && mu && !inertia_ratios_physical(*lambda, *mu)) {
    const auto [lo, hi] = physical_mu_range(*lambda);
    throw InputError(
        InputLocation{src, 0, "lambda, mu"},
        fmt::format("lambda = {:g}, mu = {:g} are not physical inertia ratios (I1 = lambda, I2 = 1 + lambda "
                    "mu, I3 = 1 violate a triangle inequality); with lambda = {:g}, mu must lie in {:.4g} .. {:.4g}",
                    *lambda, *mu, *lambda, lo, hi));
  }
}

void check_fixed_with_initial(const FixedParameters& fixed, const ModelParameters& params, std::string_view source) {
  RotationalState state;
  ModelParameters p = params;
  fixed.apply(state, p);
  if (!inertia_ratios_physical(p.lambda, p.mu))
    throw InputError(
        InputLocation{std::string(source), 0, "lambda, mu"},
        fmt::format("with the initial values, lambda = {:g}, mu = {:g} are not physical inertia ratios: fix "
                    "both, or a value inside the range the other allows",
                    p.lambda, p.mu));
}

void require_fixed_values(const FixedParameters& fixed, std::string_view source) {
  std::string bare;
  for (const auto& [name, value] : fixed.by_name)
    if (!value) bare += (bare.empty() ? "" : ", ") + name;
  if (!bare.empty())
    throw InputError(InputLocation{std::string(source), 0, bare},
                     "fixed without a value and there is no --initial file to take it from: write NAME=VALUE "
                     "(e.g. lambda=3.5) or give --initial");
}

std::vector<std::pair<double, double>> lambda_mu_grid_given_fixed(std::optional<double> lambda,
                                                                  std::optional<double> mu,
                                                                  const std::vector<std::pair<double, double>>& grid) {
  if (lambda && mu) return {{*lambda, *mu}};
  constexpr std::array<double, 5> fractions = {0.1, 0.3, 0.5, 0.7, 0.9};
  std::vector<std::pair<double, double>> out;
  if (lambda) {
    const auto [lo, hi] = physical_mu_range(*lambda);
    for (const double f : fractions) out.emplace_back(*lambda, lo + f * (hi - lo));
    return out;
  }
  if (mu) {
    const auto [lo, hi] = physical_lambda_range(*mu);
    const double top = std::min(hi, 10.0);
    for (const double f : fractions) out.emplace_back(lo + f * (top - lo), *mu);
    return out;
  }
  return grid;
}

Eigen::Vector3d principal_moments(double lambda, double mu) { return {lambda, 1.0 + lambda * mu, 1.0}; }

}  // namespace magrec
