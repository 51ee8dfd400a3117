// The inertia, the residual dipole and the constant torque in SI units, given the one scale that a
// magnetometer cannot see: a principal moment of inertia in kg m².
//
// The equations of motion (docs/model.md) hold the inertia only as the ratios λ = I1/I3 and
// μ = (I2 − I3)/I1, and the dipole only as p = m / I1 (seed units, p_SI = kDipoleSI p), so a fit
// determines every one of them up to the scale I1. With I1 [kg m²] given (`--inertia-kg-m2 I1`):
//   I3 = I1 / λ,   I2 = I1 (1/λ + μ),   m_i = kDipoleSI I1 p_i [A m²],   M_k = ε I_k [N m],
// with σ propagated from the fit's covariance to first order (I1 is taken as exact). With the
// whole principal inertia given (`--inertia-kg-m2 I1,I2,I3`, body axes 1..3), λ and μ are fixed at
// the values it implies. The dipole may then also be fixed in SI: `--fix m1=0.01` [A m²] is
// p1 = 0.01 / (kDipoleSI I1).
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

#include "magrec/estimate/fit.hpp"
#include "magrec/estimate/parameters.hpp"

namespace magrec {

// What the user said of the inertia: I1 alone, or the three principal moments.
struct InertiaInput {
  Eigen::Vector3d moments_kg_m2 = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  bool full = false;   // I2 and I3 given too (moments_kg_m2 entries 1, 2 are NaN otherwise)
  std::string source;  // "--inertia-kg-m2", "FIT.toml [fit.inertia_kg_m2]", for messages
  double I1_kg_m2() const { return moments_kg_m2[0]; }
};

// "0.03" (I1) or "0.03,0.035,0.012" (I1, I2, I3), kg m². Each must be a finite number in
// (0, 1e9] and the three, when given, a physical inertia (each moment at most the sum of the other
// two, to 1e-9 relative); InputError naming `source` otherwise.
InertiaInput parse_inertia_kg_m2(std::string_view text, std::string_view source);
InertiaInput inertia_from_values(const std::vector<double>& values_kg_m2, std::string_view source);

// λ = I1/I3 and μ = (I2 − I3)/I1 of three principal moments.
std::pair<double, double> inertia_ratios_of(const Eigen::Vector3d& moments_kg_m2);

// The fixed set in the model's units: the SI names m1, m2, m3 and the group m [A m²] turned into
// p1..p3 [seed units] with `inertia`'s I1, and with the full inertia λ and μ fixed at its ratios.
// InputError naming `source`: an SI value without `inertia`, or λ / μ fixed while the full inertia
// fixes them. A set without SI names and without `inertia` comes back unchanged.
FixedParameters fixed_in_model_units(const FixedParameters& fixed, const std::optional<InertiaInput>& inertia,
                                     std::string_view fix_source);

// One derived quantity: value and first-order σ (NaN when it depends on a parameter the fit could
// not determine; 0 when it depends on fixed parameters only).
struct PhysicalQuantity {
  std::string name;  // I1, I2, I3, m1, m2, m3, torque
  std::string unit;  // "kg m^2", "A m^2", "N m"
  double value = 0.0;
  double sigma = 0.0;
  bool given = false;  // an input (I1; I2, I3 with the full inertia), not an estimate
};

// I1..I3, m1..m3 and, with a torque axis k, the torque M_k, from a fit and the inertia input.
std::vector<PhysicalQuantity> physical_quantities(const FitResult& fit, const InertiaInput& inertia);

}  // namespace magrec
