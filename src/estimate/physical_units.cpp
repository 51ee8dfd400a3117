// SI inertia, dipole and torque from the fit's ratios and a given I1 (physical_units.hpp).
#include "magrec/estimate/physical_units.hpp"

#include <cmath>

#include <fmt/format.h>

#include "magrec/core/error.hpp"
#include "magrec/core/text.hpp"
#include "magrec/dynamics/seed_units.hpp"

namespace magrec {

namespace {

constexpr double kMaxMoment_kg_m2 = 1e9;  // beyond a space station (ISS ~1e8 kg m²): a unit slip

InputError inertia_error(std::string_view source, const std::string& what) {
  return InputError(InputLocation{std::string(source), 0, ""}, what);
}

// ∂(quantity)/∂x over the 15 fit parameters, for σ.
using Gradient = Eigen::Matrix<double, kNumFitParameters, 1>;

// σ = √(gᵀ C g) over the free parameters; NaN when g loads on a free parameter without a σ.
double propagated_sigma(const FitResult& fit, const Gradient& g) {
  const auto n = static_cast<Eigen::Index>(fit.free_indices.size());
  Eigen::VectorXd g_free(n);
  for (Eigen::Index r = 0; r < n; ++r) {
    const int index = fit.free_indices[static_cast<std::size_t>(r)];
    g_free[r] = g[index];
    if (g[index] != 0.0 && !std::isfinite(fit.sigma[static_cast<std::size_t>(index)]))
      return std::numeric_limits<double>::quiet_NaN();
  }
  if (n == 0) return 0.0;
  const double variance = g_free.dot(fit.covariance * g_free);
  return std::sqrt(std::max(variance, 0.0));
}

}  // namespace

InertiaInput inertia_from_values(const std::vector<double>& values_kg_m2, std::string_view source) {
  if (values_kg_m2.size() != 1 && values_kg_m2.size() != 3)
    throw inertia_error(source, fmt::format("expects I1 or I1,I2,I3 in kg m^2 (principal moments about body axes 1, "
                                            "2, 3), got {} values",
                                            values_kg_m2.size()));
  for (std::size_t i = 0; i < values_kg_m2.size(); ++i) {
    const double v = values_kg_m2[i];
    if (!(std::isfinite(v) && v > 0.0 && v <= kMaxMoment_kg_m2))
      throw inertia_error(
          source, fmt::format("I{} = {:g} kg m^2: a principal moment must be > 0 and at most {:g} kg m^2", i + 1, v,
                              kMaxMoment_kg_m2));
  }
  InertiaInput out;
  out.source = std::string(source);
  out.moments_kg_m2[0] = values_kg_m2[0];
  if (values_kg_m2.size() == 3) {
    out.full = true;
    out.moments_kg_m2 = Eigen::Vector3d(values_kg_m2[0], values_kg_m2[1], values_kg_m2[2]);
    const Eigen::Vector3d& m = out.moments_kg_m2;
    for (int i = 0; i < 3; ++i) {
      const double others = m.sum() - m[i];
      if (m[i] > others * (1.0 + 1e-9))
        throw inertia_error(source,
                            fmt::format("I1, I2, I3 = {:g}, {:g}, {:g} kg m^2 are not the principal moments of a "
                                        "body: I{} exceeds the sum of the other two",
                                        m[0], m[1], m[2], i + 1));
    }
  }
  return out;
}

InertiaInput parse_inertia_kg_m2(std::string_view text, std::string_view source) {
  std::vector<double> values;
  for (const std::string& item : split_trimmed(text, ',')) {
    const std::optional<double> v = parse_finite_double(item);
    if (!v)
      throw inertia_error(source, fmt::format("not a finite number: '{}' (expects I1 or I1,I2,I3 in kg m^2)", item));
    values.push_back(*v);
  }
  return inertia_from_values(values, source);
}

std::pair<double, double> inertia_ratios_of(const Eigen::Vector3d& m) { return {m[0] / m[2], (m[1] - m[2]) / m[0]}; }

FixedParameters fixed_in_model_units(const FixedParameters& fixed, const std::optional<InertiaInput>& inertia,
                                     std::string_view fix_source) {
  FixedParameters out;
  for (const auto& [name, value] : fixed.by_name) {
    if (!is_si_dipole_name(name)) {
      out.by_name[name] = value;
      continue;
    }
    const std::string p_name = "p" + name.substr(1);
    if (value && !inertia)
      throw InputError(InputLocation{std::string(fix_source), 0, name},
                       fmt::format("{} = {:g} A m^2 needs the moment of inertia I1 to become p{} (p = m / I1): give "
                                   "--inertia-kg-m2 (or FIT.toml [fit] inertia_kg_m2), or fix {} in seed units",
                                   name, *value, name.substr(1), p_name));
    out.by_name[p_name] =
        value ? std::optional<double>(*value / (seed_units::kDipoleSI * inertia->I1_kg_m2())) : std::nullopt;
  }
  if (inertia && inertia->full) {
    for (const char* name : {"lambda", "mu", "inertia"})
      if (fixed.by_name.count(name))
        throw InputError(InputLocation{std::string(fix_source), 0, name},
                         fmt::format("is fixed by the principal moments given with {} (I1, I2, I3 give lambda and mu): "
                                     "give I1 alone there, or leave {} out of the fixed list",
                                     inertia->source, name));
    const auto [lambda, mu] = inertia_ratios_of(inertia->moments_kg_m2);
    out.by_name["lambda"] = lambda;
    out.by_name["mu"] = mu;
  }
  return out;
}

std::vector<PhysicalQuantity> physical_quantities(const FitResult& fit, const InertiaInput& inertia) {
  const ModelParameters& p = fit.parameters;
  const double i1 = inertia.I1_kg_m2(), lambda = p.lambda, mu = p.mu;
  std::vector<PhysicalQuantity> out;
  auto add = [&](std::string name, std::string unit, double value, const Gradient& g, bool given) {
    out.push_back({std::move(name), std::move(unit), value, given ? 0.0 : propagated_sigma(fit, g), given});
  };
  const Gradient zero = Gradient::Zero();
  // I3 = I1/λ and I2 = I1 (1/λ + μ); with the full inertia both are inputs (λ, μ fixed at their ratios).
  Gradient g_i3 = zero, g_i2 = zero;
  g_i3[kLambda] = -i1 / (lambda * lambda);
  g_i2[kLambda] = -i1 / (lambda * lambda);
  g_i2[kMu] = i1;
  const double i3 = inertia.full ? inertia.moments_kg_m2[2] : i1 / lambda;
  const double i2 = inertia.full ? inertia.moments_kg_m2[1] : i1 * (1.0 / lambda + mu);
  add("I1", "kg m^2", i1, zero, true);
  add("I2", "kg m^2", i2, g_i2, inertia.full);
  add("I3", "kg m^2", i3, g_i3, inertia.full);
  for (int i = 0; i < 3; ++i) {
    Gradient g = zero;
    g[kP1 + i] = seed_units::kDipoleSI * i1;
    add(fmt::format("m{}", i + 1), "A m^2", seed_units::kDipoleSI * i1 * p.p_seed[i], g, false);
  }
  if (p.torque_axis >= 1 && p.torque_axis <= 3) {
    // M_k = ε I_k: I1 exact, I2 and I3 through λ, μ.
    const int k = p.torque_axis;
    const double moment = k == 1 ? i1 : k == 2 ? i2 : i3;
    Gradient g = k == 1 ? zero : k == 2 ? g_i2 : g_i3;
    if (inertia.full) g = zero;
    Gradient g_rate = g;
    g *= p.epsilon_rad_s2;
    g[kEpsilon] = moment;
    add("torque", "N m", p.epsilon_rad_s2 * moment, g, false);
    if (p.epsilon_rate_rad_s3 != 0.0) {  // a torque ramp (FitOptions::torque_rate)
      g_rate *= p.epsilon_rate_rad_s3;
      g_rate[kEpsilonRate] = moment;
      add("torque_rate", "N m/s", p.epsilon_rate_rad_s3 * moment, g_rate, false);
    }
  }
  return out;
}

}  // namespace magrec
