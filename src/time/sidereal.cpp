// GMST (IAU-82), following the expression used by SGP4 (Vallado et al. 2006, `gstime`).
#include "magrec/time/sidereal.hpp"

#include <cmath>
#include <numbers>

#include "magrec/core/angle_units.hpp"

namespace magrec {

double gmst_iau82_rad(double jd_ut1) {
  constexpr double kTwoPi = 2.0 * std::numbers::pi;
  const double tut1 = (jd_ut1 - 2451545.0) / 36525.0;
  // Seconds of time; 1 s of time = 1/240 degree.
  double temp =
      -6.2e-6 * tut1 * tut1 * tut1 + 0.093104 * tut1 * tut1 + (876600.0 * 3600.0 + 8640184.812866) * tut1 + 67310.54841;
  temp = std::fmod(temp * kRadPerDeg / 240.0, kTwoPi);
  if (temp < 0.0) temp += kTwoPi;
  return temp;
}

double gmst_iau82_rad(const JulianDate& jd_ut1) {
  // (876600 h * 3600 s/h) * T equals 86400 s times the days since J2000.0, whose fractional part
  // is the fraction of the day shifted by the half day between midnight and noon.
  const double days = (jd_ut1.whole - 2451545.0) + jd_ut1.fraction;
  const double tut1 = days / 36525.0;
  const double day_fraction = std::fmod(jd_ut1.fraction + 0.5, 1.0);
  double seconds = 86400.0 * day_fraction + 67310.54841 + ((-6.2e-6 * tut1 + 0.093104) * tut1 + 8640184.812866) * tut1;
  seconds = std::fmod(seconds, 86400.0);
  if (seconds < 0.0) seconds += 86400.0;
  return seconds * (2.0 * std::numbers::pi / 86400.0);
}

double gmst_iau82_rad(const UtcInstant& t, double dut1_s) {
  return gmst_iau82_rad(t.plus_seconds(dut1_s).julian_date());
}

}  // namespace magrec
