// The Sun's direction from the Earth's centre and the Earth's shadow on a satellite.
//
// Sun: ERFA's eraEpv00 (the Earth's heliocentric and barycentric state, a fit to JPL DE405; Earth
// position error ≤ 4.6 km over 1900-2100, i.e. ≤ 3e-8 rad in direction) gives the geometric
// geocentric Sun; the annual aberration of the Earth's barycentric velocity (eraAb, ~20.5″) turns
// it into the apparent direction, the one along which sunlight arrives in the geocentric frame and
// the axis of the shadow cone. The Sun's own light time and gravitational deflection are neglected
// (< 1e-7 rad). Result in the GCRF (ICRS axes) and in TEME (teme_gcrf.hpp). Accuracy ~1e-7 rad
// (0.02″, eraEpv00's); astropy's get_sun, built on the same series, agrees to 0.0001″
// (tests/frames/celestial_vs_astropy.py).
//
// Shadow: conical model of Montenbruck & Gill, "Satellite Orbits" §3.4.2, with a spherical Earth of
// radius 6378.137 km (no atmosphere, no oblateness) and a uniformly bright solar disc of radius
// 696 000 km. The illumination fraction is 1 minus the part of the Sun's apparent disc that the
// Earth's apparent disc covers, as seen from the satellite: 0 in the umbra, 1 in full sunlight,
// between in the penumbra (the circle-circle overlap area), and 1 − (b/a)² in the (beyond-umbra)
// annular region. In LEO a penumbra crossing lasts ~8 s at β = 0 and longer at high β angles.
// Units: km, seconds, UTC.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "magrec/orbit/sgp4.hpp"
#include "magrec/time/utc_instant.hpp"

namespace magrec {

namespace shadow_model {
inline constexpr double kEarthRadius_km = 6378.137;
inline constexpr double kSunRadius_km = 696'000.0;
}  // namespace shadow_model

struct SunDirection {
  Eigen::Vector3d unit_gcrf;  // apparent direction from the Earth's centre, GCRF
  Eigen::Vector3d unit_teme;  // the same direction in TEME
  double distance_km = 0.0;   // geometric Earth-Sun distance
};

// The Sun seen from the Earth's centre at `t` (UT1 = UTC + dut1_s, only for the TEME rotation).
SunDirection sun_direction(const UtcInstant& t, double dut1_s = 0.0);

// Fraction of the solar disc visible from a satellite at `r_sat_km` (geocentric), the Sun at
// `r_sun_km` (geocentric), both in the same frame: 0 (umbra) .. 1 (full sunlight).
double illumination_fraction(const Eigen::Vector3d& r_sat_km, const Eigen::Vector3d& r_sun_km);

// One passage through the penumbra along an orbit: the penumbra's edges (fraction 1 and 0, or the
// deepest point reached when the umbra is missed) and the time of fraction 1/2.
struct ShadowCrossing {
  bool entering = true;    // sunlight -> shadow
  UtcInstant sunlit_edge;  // where the fraction leaves (entering) or reaches (exiting) 1
  UtcInstant half;         // fraction = 1/2
  UtcInstant dark_edge;    // where the fraction reaches (entering) or leaves (exiting) 0
};

// The shadow crossings of the SGP4 orbit in [from, to], found by scanning at `scan_step_s`
// (shorter than the shortest expected sunlit or shadow arc) and refining by bisection to 1 ms.
// Crossings of the half-fraction level only are reported (a graze that stays above 1/2 is not).
std::vector<ShadowCrossing> shadow_crossings(const Sgp4& orbit, const UtcInstant& from, const UtcInstant& to,
                                             double scan_step_s = 30.0, double dut1_s = 0.0);

}  // namespace magrec
