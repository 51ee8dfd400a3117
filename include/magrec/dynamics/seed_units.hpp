// The seed's scaled units (docs/design.md §2.3), in which magrec integrates the rotational motion.
//
// [t] = 1e3 s, [x] = 1e6 m (a megametre, "Mm"), [ω] = 1e-3 s⁻¹, [h] = 1 nT,
// [p] = 0.1 g^-1/2 cm^1/2 s⁻¹ with p_SI [A·m²/(kg·m²)] = 1000 p_seed. In these units the
// magnetic term p × h° of the equations comes out directly in [ω]/[t] = 1e-6 s⁻².
#pragma once

namespace magrec::seed_units {

inline constexpr double kTime_s = 1e3;                                 // one seed time unit in seconds
inline constexpr double kLength_km = 1e3;                              // one seed length unit (1e6 m) in km
inline constexpr double kRate_rad_s = 1e-3;                            // one seed angular-rate unit in rad/s
inline constexpr double kAcceleration_rad_s2 = kRate_rad_s / kTime_s;  // one seed unit of ω' (1e-6 rad/s²)
inline constexpr double kJerk_rad_s3 =
    kAcceleration_rad_s2 / kTime_s;              // one seed unit of the torque ramp ε̇ (1e-9 rad/s³)
inline constexpr double kDipoleSI = 1e3;         // p_SI [A·m²/(kg·m²)] per seed unit
inline constexpr double kEarthMu = 398.6004418;  // μ_E in (1e6 m)³/(1e3 s)² (= 3.986004418e14 m³/s²)

}  // namespace magrec::seed_units
