// SGP4 initialisation: TLE mean elements -> Brouwer mean motion, secular rates and drag
// coefficients (STR#3 §6 "SGP4" first part, with the Vallado et al. 2006 revisions), and the
// Greenwich sidereal angle at epoch in both operation modes.
//
// Units: Earth radii, minutes, radians (see sgp4_internal.hpp).
#include <cmath>
#include <numbers>

#include "magrec/core/angle_units.hpp"
#include "magrec/time/sidereal.hpp"
#include "orbit/sgp4_internal.hpp"

namespace magrec::sgp4_detail {
namespace {

// Julian date of the SGP4 epoch origin, 1949 December 31 00:00 UT.
constexpr double kJd1950 = 2433281.5;

// Greenwich sidereal angle at epoch with the older formula of the AFSPC code (opsmode 'a'):
// referred to 1970 January 1 0h, with the sidereal rate split into whole days and fraction.
double gsto_afspc(double epoch_days_since_1950) {
  const double days_since_1970 = epoch_days_since_1950 - 7305.0;
  const double whole_days = std::floor(days_since_1970 + 1.0e-8);
  const double day_fraction = days_since_1970 - whole_days;
  constexpr double kRatePerDay = 1.72027916940703639e-2;  // rad/day beyond one turn
  constexpr double kAngleAt1970 = 1.7321343856509374;     // rad at 1970 Jan 1 0h
  constexpr double kQuadratic = 5.07551419432269442e-15;  // rad/day²
  const double rate_with_turn = kRatePerDay + kTwoPi;     // full rotation rate per day
  double gsto = std::fmod(kAngleAt1970 + kRatePerDay * whole_days + rate_with_turn * day_fraction +
                              days_since_1970 * days_since_1970 * kQuadratic,
                          kTwoPi);
  if (gsto < 0.0) gsto += kTwoPi;
  return gsto;
}

}  // namespace

Model initialize_model(const Tle& tle, GravityModel gravity, OpsMode mode) {
  Model m;
  m.gravity = gravity_constants(gravity);
  m.mode = mode;
  const GravityConstants& g = m.gravity;

  // ---- TLE units -> SGP4 units (rev/day -> rad/min, degrees -> radians).
  const double rev_per_day_per_rad_per_min = 1440.0 / (2.0 * std::numbers::pi);
  m.no_kozai = tle.mean_motion_rev_per_day / rev_per_day_per_rad_per_min;
  m.ecco = tle.eccentricity;
  m.inclo = tle.inclination_deg * kRadPerDeg;
  m.nodeo = tle.raan_deg * kRadPerDeg;
  m.argpo = tle.arg_perigee_deg * kRadPerDeg;
  m.mo = tle.mean_anomaly_deg * kRadPerDeg;
  m.bstar = tle.bstar_per_earth_radius;

  // The epoch is first rounded to one double Julian date (ulp 4.7e-10 day) and then referred to
  // 1950, exactly as the reference implementation does ((jdsatepoch + jdsatepochF) - 2433281.5).
  // This matters: the lunar-solar periodics of very eccentric deep-space orbits are sensitive to
  // the epoch (SGP4-VER.TLE's WIND, e = 0.97: 4e-6 km for the 1e-11 day of that rounding), so
  // keeping the exact epoch would put us outside 1e-6 km of the published outputs.
  const JulianDate jd = tle.epoch.julian_date();
  const double jd_epoch = jd.whole + jd.fraction;
  m.epoch_days_since_1950 = jd_epoch - kJd1950;

  // ---- Recover the Brouwer mean motion n''_o from the Kozai mean motion (STR#3 §6, INITL):
  // a1 = (ke/n0)^(2/3), δ1 = (3/2) k2 (3cos²i - 1) / (a1² β0³), a0 = a1 (1 - δ1/3 - δ1² - 134/81 δ1³),
  // δ0 = (3/2) k2 (3cos²i - 1) / (a0² β0³), n''_o = n0 / (1 + δ0); with k2 = J2/2 (aE = 1).
  const double eccsq = m.ecco * m.ecco;
  const double omeosq = 1.0 - eccsq;  // β0²
  const double rteosq = std::sqrt(omeosq);
  const double cosio = std::cos(m.inclo);
  const double cosio2 = cosio * cosio;
  const double sinio = std::sin(m.inclo);
  const double a1 = std::pow(g.xke / m.no_kozai, kTwoThirds);
  const double d1 = 0.75 * g.j2 * (3.0 * cosio2 - 1.0) / (rteosq * omeosq);
  double delta = d1 / (a1 * a1);
  const double a0 = a1 * (1.0 - delta * delta - delta * (1.0 / 3.0 + 134.0 * delta * delta / 81.0));
  delta = d1 / (a0 * a0);
  m.no_unkozai = m.no_kozai / (1.0 + delta);
  const double ao = std::pow(g.xke / m.no_unkozai, kTwoThirds);  // a''_o [er]
  const double po = ao * omeosq;                                 // semi-latus rectum [er]
  const double con42 = 1.0 - 5.0 * cosio2;
  m.con41 = -con42 - cosio2 - cosio2;  // 3cos²i - 1
  const double posq = po * po;
  const double rp = ao * (1.0 - m.ecco);  // perigee radius [er]

  m.gsto = (mode == OpsMode::kAfspc) ? gsto_afspc(m.epoch_days_since_1950) : gmst_iau82_rad(jd_epoch);

  // ---- Atmosphere: s and (q0 - s)^4 with q0 = 120 km, s = 78 km above the surface, lowered for
  // perigees below 156 km (s = perigee - 78 km, but not below 20 km when perigee < 98 km).
  const double s_default = 78.0 / g.radius_km + 1.0;
  const double q0_minus_s = (120.0 - 78.0) / g.radius_km;
  double sfour = s_default;
  double qzms24 = q0_minus_s * q0_minus_s * q0_minus_s * q0_minus_s;
  const double perigee_km = (rp - 1.0) * g.radius_km;
  if (perigee_km < 156.0) {
    double s_km = perigee_km - 78.0;
    if (perigee_km < 98.0) s_km = 20.0;
    const double q = (120.0 - s_km) / g.radius_km;
    qzms24 = q * q * q * q;
    sfour = s_km / g.radius_km + 1.0;
  }
  // Perigee below 220 km: the simplified drag model (no t³..t⁵ terms, no δω, δM).
  m.simplified_drag = rp < (220.0 / g.radius_km + 1.0);

  // ---- Drag coefficients C1..C5 (STR#3 §6): ξ = 1/(a''_o - s), η = a''_o e ξ.
  const double pinvsq = 1.0 / posq;
  const double tsi = 1.0 / (ao - sfour);  // ξ
  m.eta = ao * m.ecco * tsi;
  const double etasq = m.eta * m.eta;
  const double eeta = m.ecco * m.eta;
  const double psisq = std::fabs(1.0 - etasq);
  const double coef = qzms24 * std::pow(tsi, 4.0);  // (q0 - s)^4 ξ^4
  const double coef1 = coef / std::pow(psisq, 3.5);
  const double cc2 = coef1 * m.no_unkozai *
                     (ao * (1.0 + 1.5 * etasq + eeta * (4.0 + etasq)) +
                      0.375 * g.j2 * tsi / psisq * m.con41 * (8.0 + 3.0 * etasq * (8.0 + etasq)));
  m.cc1 = m.bstar * cc2;
  double cc3 = 0.0;
  if (m.ecco > 1.0e-4) cc3 = -2.0 * coef * tsi * g.j3_over_j2 * m.no_unkozai * sinio / m.ecco;
  m.x1mth2 = 1.0 - cosio2;
  m.cc4 = 2.0 * m.no_unkozai * coef1 * ao * omeosq *
          (m.eta * (2.0 + 0.5 * etasq) + m.ecco * (0.5 + 2.0 * etasq) -
           g.j2 * tsi / (ao * psisq) *
               (-3.0 * m.con41 * (1.0 - 2.0 * eeta + etasq * (1.5 - 0.5 * eeta)) +
                0.75 * m.x1mth2 * (2.0 * etasq - eeta * (1.0 + etasq)) * std::cos(2.0 * m.argpo)));
  m.cc5 = 2.0 * coef1 * ao * omeosq * (1.0 + 2.75 * (etasq + eeta) + eeta * etasq);

  // ---- Secular rates from J2 (to second order) and J4 (STR#3 §6: Ṁ, ω̇, Ω̇).
  const double cosio4 = cosio2 * cosio2;
  const double temp1 = 1.5 * g.j2 * pinvsq * m.no_unkozai;
  const double temp2 = 0.5 * temp1 * g.j2 * pinvsq;
  const double temp3 = -0.46875 * g.j4 * pinvsq * pinvsq * m.no_unkozai;
  m.mdot =
      m.no_unkozai + 0.5 * temp1 * rteosq * m.con41 + 0.0625 * temp2 * rteosq * (13.0 - 78.0 * cosio2 + 137.0 * cosio4);
  m.argpdot = -0.5 * temp1 * con42 + 0.0625 * temp2 * (7.0 - 114.0 * cosio2 + 395.0 * cosio4) +
              temp3 * (3.0 - 36.0 * cosio2 + 49.0 * cosio4);
  const double xhdot1 = -temp1 * cosio;
  m.nodedot = xhdot1 + (0.5 * temp2 * (4.0 - 19.0 * cosio2) + 2.0 * temp3 * (3.0 - 7.0 * cosio2)) * cosio;
  const double xpidot = m.argpdot + m.nodedot;
  m.omgcof = m.bstar * cc3 * std::cos(m.argpo);
  m.xmcof = 0.0;
  if (m.ecco > 1.0e-4) m.xmcof = -kTwoThirds * coef * m.bstar / eeta;
  m.nodecf = 3.5 * omeosq * xhdot1 * m.cc1;
  m.t2cof = 1.5 * m.cc1;

  // ---- Long-period J3 coefficients (STR#3: A_{3,0}/k2 terms) and short-period factors.
  const double one_plus_cos = (std::fabs(cosio + 1.0) > kSmallOnePlusCosI) ? (1.0 + cosio) : kSmallOnePlusCosI;
  m.xlcof = -0.25 * g.j3_over_j2 * sinio * (3.0 + 5.0 * cosio) / one_plus_cos;
  m.aycof = -0.5 * g.j3_over_j2 * sinio;
  const double delmotemp = 1.0 + m.eta * std::cos(m.mo);
  m.delmo = delmotemp * delmotemp * delmotemp;
  m.sinmao = std::sin(m.mo);
  m.x7thm1 = 7.0 * cosio2 - 1.0;

  // ---- Deep space: period 2π/n''_o of 225 minutes or more (STR#3 §10, SDP4).
  if (kTwoPi / m.no_unkozai >= 225.0) {
    m.deep_space = true;
    m.simplified_drag = true;
    initialize_deep_space(m, DeepSpaceInitInputs{eccsq, xpidot});
  }

  // ---- Higher-order drag terms D2..D4 and the mean-longitude polynomial (STR#3 §6).
  if (!m.simplified_drag) {
    const double cc1sq = m.cc1 * m.cc1;
    m.d2 = 4.0 * ao * tsi * cc1sq;
    const double temp = m.d2 * tsi * m.cc1 / 3.0;
    m.d3 = (17.0 * ao + sfour) * temp;
    m.d4 = 0.5 * temp * ao * tsi * (221.0 * ao + 31.0 * sfour) * m.cc1;
    m.t3cof = m.d2 + 2.0 * cc1sq;
    m.t4cof = 0.25 * (3.0 * m.d3 + m.cc1 * (12.0 * m.d2 + 10.0 * cc1sq));
    m.t5cof = 0.2 * (3.0 * m.d4 + 12.0 * m.cc1 * m.d3 + 6.0 * m.d2 * m.d2 + 15.0 * cc1sq * (2.0 * m.d2 + cc1sq));
  }
  return m;
}

}  // namespace magrec::sgp4_detail
