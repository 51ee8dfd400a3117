// Internal to the SGP4/SDP4 implementation (src/orbit/sgp4_*.cpp): the coefficients computed once
// at initialisation and the functions that share them.
//
// Units are SGP4's canonical ones: distance in Earth radii (er), time in minutes, angles in
// radians, mean motion in rad/min, B* in 1/er. Symbols follow Spacetrack Report #3 (STR#3,
// Hoots & Roehrich 1980) and, for the deep-space part, the variable names of Vallado et al. 2006
// (AIAA 2006-6753), so that each line can be checked against the published text.
#pragma once

#include <numbers>
#include <string>

#include "magrec/orbit/sgp4.hpp"

namespace magrec::sgp4_detail {

inline constexpr double kPi = std::numbers::pi;
inline constexpr double kTwoPi = 2.0 * std::numbers::pi;
inline constexpr double kTwoThirds = 2.0 / 3.0;
// STR#3 guard for 1 + cos i in the long-period coefficient when i is 180 deg.
inline constexpr double kSmallOnePlusCosI = 1.5e-12;

// Earth constants of one gravity model (STR#3 §12 / Vallado 2006 getgravconst).
struct GravityConstants {
  double mu_km3_s2 = 0.0;         // gravitational parameter
  double radius_km = 0.0;         // equatorial radius aE = 1 er
  double xke = 0.0;               // sqrt(GM) in er^1.5 / min
  double minutes_per_unit = 0.0;  // 1 / xke
  double j2 = 0.0, j3 = 0.0, j4 = 0.0;
  double j3_over_j2 = 0.0;
};
GravityConstants gravity_constants(GravityModel model);

// Coefficients of the long-period lunar or solar periodics (STR#3 §10 DPPER): the perturbation of
// each element is X2 f2 + X3 f3 (+ X4 sin f), f the body's true anomaly (Vallado names in brackets
// for the sun [se2 ...] / the moon [ee2 ...]).
struct BodyPeriodics {
  double e2 = 0.0, e3 = 0.0;               // eccentricity    [se2 se3 / ee2 e3]
  double i2 = 0.0, i3 = 0.0;               // inclination     [si2 si3 / xi2 xi3]
  double l2 = 0.0, l3 = 0.0, l4 = 0.0;     // mean longitude  [sl2..sl4 / xl2..xl4]
  double gh2 = 0.0, gh3 = 0.0, gh4 = 0.0;  // arg. perigee + node [sgh2.. / xgh2..]
  double h2 = 0.0, h3 = 0.0;               // node            [sh2 sh3 / xh2 xh3]
  double mean_anomaly_epoch_rad = 0.0;     // body's mean anomaly at epoch [zmos / zmol]
};

// Deep-space resonance class (Vallado irez).
enum class Resonance { kNone = 0, kOneDay = 1, kHalfDay = 2 };

// Resonance integrator constants (STR#3 §10 DSINIT / DSPACE).
struct ResonanceTerms {
  Resonance kind = Resonance::kNone;
  // 12-hour resonance: the ten D_lmpq coefficients.
  double d2201 = 0.0, d2211 = 0.0, d3210 = 0.0, d3222 = 0.0, d4410 = 0.0;
  double d4422 = 0.0, d5220 = 0.0, d5232 = 0.0, d5421 = 0.0, d5433 = 0.0;
  // 24-hour resonance: δ1, δ2, δ3.
  double del1 = 0.0, del2 = 0.0, del3 = 0.0;
  double xfact = 0.0;  // secular rate of the resonance angle minus the mean motion [rad/min]
  double xlamo = 0.0;  // resonance angle λ at epoch [rad]
};

// Everything SGP4 needs after initialisation. Immutable once built.
struct Model {
  GravityConstants gravity;
  OpsMode mode = OpsMode::kImproved;

  // Mean elements at epoch.
  double ecco = 0.0, inclo = 0.0, nodeo = 0.0, argpo = 0.0, mo = 0.0;
  double no_kozai = 0.0;    // mean motion as in the TLE (Kozai) [rad/min]
  double no_unkozai = 0.0;  // Brouwer mean motion n''_o [rad/min]
  double bstar = 0.0;
  double epoch_days_since_1950 = 0.0;  // days since 1949-12-31 00:00 UTC
  double gsto = 0.0;                   // Greenwich sidereal angle at epoch [rad]

  bool deep_space = false;       // SDP4 (period >= 225 min)
  bool simplified_drag = false;  // perigee below 220 km: drop the t^3..t^5 drag terms

  // Near-earth secular and drag coefficients (STR#3 §6).
  double eta = 0.0;                                           // η
  double cc1 = 0.0, cc4 = 0.0, cc5 = 0.0;                     // C1, C4, C5
  double d2 = 0.0, d3 = 0.0, d4 = 0.0;                        // D2, D3, D4
  double t2cof = 0.0, t3cof = 0.0, t4cof = 0.0, t5cof = 0.0;  // mean-longitude drag polynomial
  double mdot = 0.0;                                          // secular rate of the mean anomaly Ṁ [rad/min]
  double argpdot = 0.0;                                       // secular rate of the argument of perigee ω̇
  double nodedot = 0.0;                                       // secular rate of the node Ω̇
  double nodecf = 0.0;                                        // node drag coefficient (times t²)
  double omgcof = 0.0;                                        // B* C3 cos ω_o
  double xmcof = 0.0;                                         // -2/3 (q0 - s)^4 B* ξ^4 / (e η)
  double delmo = 0.0;                                         // (1 + η cos M_o)^3
  double sinmao = 0.0;                                        // sin M_o
  // Long-period (J3) and short-period (J2) coefficients for the epoch inclination.
  double aycof = 0.0, xlcof = 0.0;
  double con41 = 0.0, x1mth2 = 0.0, x7thm1 = 0.0;  // 3cos²i-1, 1-cos²i, 7cos²i-1

  // Deep space: lunar-solar periodics, secular rates and resonance.
  BodyPeriodics sun, moon;
  double dedt = 0.0, didt = 0.0, dmdt = 0.0, dnodt = 0.0, domdt = 0.0;
  ResonanceTerms resonance;
};

// Builds the model from a TLE (sgp4_init.cpp). Does not run the epoch check.
Model initialize_model(const Tle& tle, GravityModel gravity, OpsMode mode);

// Quantities from the near-earth initialisation that the deep-space initialisation needs.
struct DeepSpaceInitInputs {
  double eccsq = 0.0;   // e_o²
  double xpidot = 0.0;  // ω̇ + Ω̇
};
// Fills the lunar-solar and resonance parts of `model` (sgp4_deep_space.cpp).
void initialize_deep_space(Model& model, const DeepSpaceInitInputs& inputs);

// Mean elements while they are being updated by the secular terms.
struct MeanElements {
  double ecc = 0.0, incl = 0.0, node = 0.0, argp = 0.0, mean_anomaly = 0.0;
  double mean_motion = 0.0;  // [rad/min]
};
// Adds the lunar-solar secular terms and the resonance effects at t minutes (DSPACE).
void apply_deep_space_secular(const Model& model, double t_min, MeanElements& elements);
// Adds the lunar-solar long-period periodics at t minutes (DPPER, init = 'n').
void apply_lunar_solar_periodics(const Model& model, double t_min, MeanElements& elements);

// Result of one propagation without exceptions (for the hot path and the checks).
struct Outcome {
  int error = 0;           // 0 or an Sgp4ErrorCode
  double offending = 0.0;  // the value that failed the check (eccentricity, radius, ...)
  TemeState state;         // valid when error == 0 (also filled for error 6)
};
Outcome propagate_model(const Model& model, double t_min);

// Human-readable description of an error outcome.
std::string describe_error(int code, double offending_value);

}  // namespace magrec::sgp4_detail
