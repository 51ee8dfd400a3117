// The Sun's direction and the Earth's shadow (environment/sun_shadow.hpp) against independent
// references: the Astronomical Almanac's low-precision solar coordinates (0.01° over 1950-2050),
// the analytic geometry of the shadow cone, and the sun-sensor record of SUCHAI-3 on 2023-09-04
// (the shared real dataset: all three sun-sensor currents fall to 0 at 15:07:28 UTC after fading
// from 15:07:17, and come back at 15:42:43). astropy's get_sun: tests/frames/celestial_vs_astropy.py.
#include <cmath>
#include <numbers>

#include <gtest/gtest.h>
#include <Eigen/Geometry>

#include "magrec/core/error.hpp"
#include "magrec/environment/sun_shadow.hpp"
#include "magrec/orbit/tle.hpp"

using namespace magrec;

namespace {
constexpr double kDeg = std::numbers::pi / 180.0;

// Astronomical Almanac (section C, "low precision formulas for the Sun"): apparent coordinates of
// date, 0.01° over 1950-2050. n = days from J2000.0 (TT ≈ UTC here: 69 s moves the Sun 0.0008°).
Eigen::Vector3d almanac_sun_of_date(const UtcInstant& t) {
  const double n = t.julian_date().value() - 2451545.0;
  const double L = (280.460 + 0.9856474 * n) * kDeg, g = (357.528 + 0.9856003 * n) * kDeg;
  const double lambda = L + (1.915 * std::sin(g) + 0.020 * std::sin(2 * g)) * kDeg;
  const double eps = (23.439 - 0.0000004 * n) * kDeg;
  return {std::cos(lambda), std::cos(eps) * std::sin(lambda), std::sin(eps) * std::sin(lambda)};
}

double angle_deg(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b)) / kDeg;
}
}  // namespace

TEST(SunDirection, MatchesTheAlmanacLowPrecisionFormula) {
  // TEME's equator and equinox are of date (true equator, mean equinox: within the nutation in
  // longitude, ≤ 0.005°, of the Almanac's frame), so the comparison is in TEME: 0.01° + 0.005°.
  for (const char* iso : {"1995-03-21T06:00:00Z", "2003-06-21T12:00:00Z", "2013-05-16T20:25:29Z",
                          "2023-09-04T15:00:00Z", "2031-12-01T00:00:00Z", "2045-09-23T18:00:00Z"}) {
    const UtcInstant t = UtcInstant::parse(iso);
    const SunDirection sun = sun_direction(t);
    EXPECT_NEAR(sun.unit_teme.norm(), 1.0, 1e-15);
    EXPECT_LT(angle_deg(sun.unit_teme, almanac_sun_of_date(t)), 0.015) << iso;
    // Earth-Sun distance: 0.98329-1.01671 au.
    EXPECT_GT(sun.distance_km, 0.9832 * 1.495978707e8) << iso;
    EXPECT_LT(sun.distance_km, 1.0168 * 1.495978707e8) << iso;
  }
}

TEST(Shadow, BehindTheEarthSunwardAndAbove) {
  const Eigen::Vector3d s = Eigen::Vector3d(1, 2, -0.5).normalized();
  const Eigen::Vector3d r_sun = s * 1.496e8;
  const Eigen::Vector3d across = s.cross(Eigen::Vector3d::UnitZ()).normalized();
  EXPECT_EQ(illumination_fraction(-7000.0 * s, r_sun), 0.0);      // on the axis behind the Earth
  EXPECT_EQ(illumination_fraction(7000.0 * s, r_sun), 1.0);       // between the Earth and the Sun
  EXPECT_EQ(illumination_fraction(7000.0 * across, r_sun), 1.0);  // over the terminator
  // Either side of the umbra's edge 1000 km behind the Earth's centre, where the umbra's radius is
  // R − x (R_sun − R)/d to 0.1 km (R = 6378.137 km, x = 1000 km, d the Sun's distance).
  const double umbra_radius_km = 6378.137 - 1000.0 * (696000.0 - 6378.137) / 1.496e8;
  EXPECT_EQ(illumination_fraction(-1000.0 * s + (umbra_radius_km - 0.5) * across, r_sun), 0.0);
  EXPECT_GT(illumination_fraction(-1000.0 * s + (umbra_radius_km + 0.5) * across, r_sun), 0.0);
  EXPECT_LT(illumination_fraction(-1000.0 * s + (umbra_radius_km + 0.5) * across, r_sun),
            0.05);  // penumbra ~9 km wide there
  // Beyond the umbra's apex (~1.38 million km) the Earth's disc is inside the Sun's: annular.
  const double f = illumination_fraction(-3.0e6 * s, r_sun);
  const double a = std::asin(696000.0 / (1.496e8 + 3.0e6)), b = std::asin(6378.137 / 3.0e6);
  EXPECT_NEAR(f, 1.0 - (b * b) / (a * a), 1e-12);
  EXPECT_THROW(illumination_fraction(Eigen::Vector3d(6000, 0, 0), r_sun), InputError);
}

TEST(Shadow, PenumbraCrossingOfACircularLeoOrbitIsMonotoneAndLastsTwoSunRadii) {
  // A 500-km circular orbit in the plane of the Sun (β = 0), Sun along +x. The angle c between the
  // Earth's centre and the Sun seen from the satellite is π − φ (φ the angle from the sub-solar
  // point, growing at the mean motion n), so the fraction falls from 1 to 0 while c goes from
  // b + a to b − a: a duration 2a/n (a the Sun's apparent radius), ~8.4 s.
  const double radius_km = 6878.137, mu = 398600.4418, d_sun = 1.496e8;
  const double n = std::sqrt(mu / (radius_km * radius_km * radius_km));
  const Eigen::Vector3d r_sun(d_sun, 0, 0);
  const double a = std::asin(696000.0 / d_sun), b = std::asin(6378.137 / radius_km);
  const double phi_entry = std::numbers::pi - b;  // the Earth's limb on the Sun's centre
  double previous = 1.0, t_first_below_one = NAN, t_last_above_zero = NAN;
  for (double t = -10.0; t <= 10.0; t += 0.01) {
    const double phi = phi_entry + n * t;
    const double f = illumination_fraction(radius_km * Eigen::Vector3d(std::cos(phi), std::sin(phi), 0), r_sun);
    EXPECT_LE(f, previous + 1e-15) << t;  // monotone
    if (f < 1.0 && std::isnan(t_first_below_one)) t_first_below_one = t;
    if (f > 0.0) t_last_above_zero = t;
    if (std::abs(t) < 0.005) {
      EXPECT_NEAR(f, 0.5, 0.01);  // the limb through the Sun's centre
    }
    previous = f;
  }
  const double duration_s = t_last_above_zero - t_first_below_one;
  EXPECT_NEAR(duration_s, 2 * a / n, 0.03);
  EXPECT_GT(duration_s, 7.0);
  EXPECT_LT(duration_s, 10.0);
  std::printf("beta = 0 penumbra at 500 km: %.2f s (2a/n = %.2f s)\n", duration_s, 2 * a / n);
}

TEST(Shadow, Suchai3EclipseMatchesTheSunSensors) {
  // The element set nearest the session's middle (shared dataset suchai3_tle_2023-08-29_2023-09-10.txt,
  // NORAD 52191, CelesTrak/Space-Track).
  const Tle tle = parse_tle("1 52191U 22033AL  23247.77431173  .00022171  00000+0  61178-3 0  9997",
                            "2 52191  97.3601 329.3497 0007739 208.8387 151.2430 15.37072592 79491");
  const std::vector<ShadowCrossing> crossings =
      shadow_crossings(Sgp4(tle), UtcInstant::parse("2023-09-04T14:48:23Z"), UtcInstant::parse("2023-09-04T16:18:22Z"));
  ASSERT_EQ(crossings.size(), 2u);
  const ShadowCrossing &entry = crossings[0], &exit = crossings[1];
  EXPECT_TRUE(entry.entering);
  EXPECT_FALSE(exit.entering);
  // Sun sensors: dark from 15:07:28 (fading over the 11 s before) to 15:42:43.
  EXPECT_NEAR(entry.half.seconds_since(UtcInstant::parse("2023-09-04T15:07:23Z")), 0.0, 60.0);
  EXPECT_NEAR(exit.half.seconds_since(UtcInstant::parse("2023-09-04T15:42:42Z")), 0.0, 60.0);
  for (const ShadowCrossing& c : crossings) {
    const double width_s = std::abs(c.dark_edge.seconds_since(c.sunlit_edge));
    EXPECT_GT(width_s, 5.0);
    EXPECT_LT(width_s, 30.0);
    std::printf("%s: penumbra %s .. %s, half %s (%.1f s wide)\n", c.entering ? "entry" : "exit",
                c.sunlit_edge.iso8601(1).c_str(), c.dark_edge.iso8601(1).c_str(), c.half.iso8601(1).c_str(), width_s);
  }
}
