// GMST (IAU-82), following the expression used by SGP4 (Vallado et al. 2006, `gstime`).
#include "magrec/time/sidereal.hpp"

#include <cmath>
#include <numbers>

namespace magrec {

double gmst_iau82_rad(double jd_ut1) {
  constexpr double kTwoPi = 2.0 * std::numbers::pi;
  constexpr double kDegToRad = std::numbers::pi / 180.0;
  const double tut1 = (jd_ut1 - 2451545.0) / 36525.0;
  // Seconds of time; 1 s of time = 1/240 degree.
  double temp = -6.2e-6 * tut1 * tut1 * tut1 + 0.093104 * tut1 * tut1 +
                (876600.0 * 3600.0 + 8640184.812866) * tut1 + 67310.54841;
  temp = std::fmod(temp * kDegToRad / 240.0, kTwoPi);
  if (temp < 0.0) temp += kTwoPi;
  return temp;
}

double gmst_iau82_rad(const UtcInstant& t, double dut1_s) {
  const JulianDate jd = t.plus_seconds(dut1_s).julian_date();
  return gmst_iau82_rad(jd.whole + jd.fraction);
}

}  // namespace magrec
