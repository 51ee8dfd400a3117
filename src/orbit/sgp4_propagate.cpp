// SGP4 propagation to a time since epoch: secular gravity and drag, deep-space terms, long-period
// periodics, Kepler's equation, short-period periodics and the TEME position/velocity
// (STR#3 §6 "SGP4" second part, Vallado et al. 2006 sgp4).
//
// Internal units: Earth radii and minutes; the output is converted to km and km/s.
#include <cmath>

#include "orbit/sgp4_internal.hpp"

namespace magrec::sgp4_detail {

Outcome propagate_model(const Model& m, double t) {
  Outcome out;
  const GravityConstants& g = m.gravity;

  // ---- Secular effects of gravity and drag (STR#3 §6): M_DF, ω_DF, Ω_DF, then δω, δM and the
  // drag polynomials in t for a, e and L.
  const double xmdf = m.mo + m.mdot * t;
  const double argpdf = m.argpo + m.argpdot * t;
  const double nodedf = m.nodeo + m.nodedot * t;
  MeanElements el;
  el.argp = argpdf;
  el.mean_anomaly = xmdf;
  const double t2 = t * t;
  el.node = nodedf + m.nodecf * t2;
  double tempa = 1.0 - m.cc1 * t;
  double tempe = m.bstar * m.cc4 * t;
  double templ = m.t2cof * t2;
  if (!m.simplified_drag) {
    const double delomg = m.omgcof * t;
    const double delmtemp = 1.0 + m.eta * std::cos(xmdf);
    const double delm = m.xmcof * (delmtemp * delmtemp * delmtemp - m.delmo);
    const double temp = delomg + delm;
    el.mean_anomaly = xmdf + temp;
    el.argp = argpdf - temp;
    const double t3 = t2 * t;
    const double t4 = t3 * t;
    tempa = tempa - m.d2 * t2 - m.d3 * t3 - m.d4 * t4;
    tempe = tempe + m.bstar * m.cc5 * (std::sin(el.mean_anomaly) - m.sinmao);
    templ = templ + m.t3cof * t3 + t4 * (m.t4cof + t * m.t5cof);
  }
  el.mean_motion = m.no_unkozai;
  el.ecc = m.ecco;
  el.incl = m.inclo;
  if (m.deep_space) apply_deep_space_secular(m, t, el);

  if (el.mean_motion <= 0.0) {
    out.error = kSgp4NegativeMeanMotion;
    out.offending = el.mean_motion;
    return out;
  }
  const double am = std::pow(g.xke / el.mean_motion, kTwoThirds) * tempa * tempa;  // a [er]
  const double nm = g.xke / std::pow(am, 1.5);
  double em = el.ecc - tempe;
  if (em >= 1.0 || em < -0.001) {
    out.error = kSgp4MeanEccentricity;
    out.offending = em;
    return out;
  }
  if (em < 1.0e-6) em = 1.0e-6;  // avoid dividing by zero below
  el.mean_anomaly = el.mean_anomaly + m.no_unkozai * templ;
  double xlm = el.mean_anomaly + el.argp + el.node;  // mean longitude L
  el.node = std::fmod(el.node, kTwoPi);
  el.argp = std::fmod(el.argp, kTwoPi);
  xlm = std::fmod(xlm, kTwoPi);
  el.mean_anomaly = std::fmod(xlm - el.argp - el.node, kTwoPi);
  el.ecc = em;
  el.mean_motion = nm;

  // ---- Lunar-solar long-period periodics (deep space only).
  double sinip = 0.0, cosip = 0.0;
  double aycof = m.aycof, xlcof = m.xlcof;
  double con41 = m.con41, x1mth2 = m.x1mth2, x7thm1 = m.x7thm1;
  if (m.deep_space) {
    apply_lunar_solar_periodics(m, t, el);
    if (el.incl < 0.0) {
      el.incl = -el.incl;
      el.node = el.node + kPi;
      el.argp = el.argp - kPi;
    }
    if (el.ecc < 0.0 || el.ecc > 1.0) {
      out.error = kSgp4PerturbedEccentricity;
      out.offending = el.ecc;
      return out;
    }
    // The J3 long-period and J2 short-period factors follow the perturbed inclination.
    sinip = std::sin(el.incl);
    cosip = std::cos(el.incl);
    aycof = -0.5 * g.j3_over_j2 * sinip;
    const double one_plus_cos = (std::fabs(cosip + 1.0) > kSmallOnePlusCosI) ? (1.0 + cosip) : kSmallOnePlusCosI;
    xlcof = -0.25 * g.j3_over_j2 * sinip * (3.0 + 5.0 * cosip) / one_plus_cos;
    const double cosisq = cosip * cosip;
    con41 = 3.0 * cosisq - 1.0;
    x1mth2 = 1.0 - cosisq;
    x7thm1 = 7.0 * cosisq - 1.0;
  } else {
    sinip = std::sin(el.incl);
    cosip = std::cos(el.incl);
  }
  const double ep = el.ecc;

  // ---- Long-period periodics from J3 (STR#3: a_xN, a_yN, L_T).
  const double axnl = ep * std::cos(el.argp);
  double temp = 1.0 / (am * (1.0 - ep * ep));
  const double aynl = ep * std::sin(el.argp) + temp * aycof;
  const double xl = el.mean_anomaly + el.argp + el.node + temp * xlcof * axnl;

  // ---- Kepler's equation for E + ω (STR#3), Newton steps limited to 0.95 rad, at most 10.
  const double u = std::fmod(xl - el.node, kTwoPi);
  double eo1 = u;
  double tem5 = 9999.9;
  double sineo1 = 0.0, coseo1 = 0.0;
  for (int iteration = 1; std::fabs(tem5) >= 1.0e-12 && iteration <= 10; ++iteration) {
    sineo1 = std::sin(eo1);
    coseo1 = std::cos(eo1);
    tem5 = 1.0 - coseo1 * axnl - sineo1 * aynl;
    tem5 = (u - aynl * coseo1 + axnl * sineo1 - eo1) / tem5;
    if (std::fabs(tem5) >= 0.95) tem5 = tem5 > 0.0 ? 0.95 : -0.95;
    eo1 = eo1 + tem5;
  }

  // ---- Short-period preliminary quantities (STR#3: e cos E, e sin E, e_L², p_L, r, ṙ, r ḟ, u).
  const double ecose = axnl * coseo1 + aynl * sineo1;
  const double esine = axnl * sineo1 - aynl * coseo1;
  const double el2 = axnl * axnl + aynl * aynl;
  const double pl = am * (1.0 - el2);
  if (pl < 0.0) {
    out.error = kSgp4NegativeSemiLatusRectum;
    out.offending = pl;
    return out;
  }
  const double rl = am * (1.0 - ecose);
  const double rdotl = std::sqrt(am) * esine / rl;
  const double rvdotl = std::sqrt(pl) / rl;
  const double betal = std::sqrt(1.0 - el2);
  temp = esine / (1.0 + betal);
  const double sinu = am / rl * (sineo1 - aynl - axnl * temp);
  const double cosu = am / rl * (coseo1 - axnl + aynl * temp);
  double su = std::atan2(sinu, cosu);
  const double sin2u = (cosu + cosu) * sinu;
  const double cos2u = 1.0 - 2.0 * sinu * sinu;
  temp = 1.0 / pl;
  const double temp1 = 0.5 * g.j2 * temp;
  const double temp2 = temp1 * temp;

  // ---- Short-period periodics from J2 (STR#3: r_k, u_k, Ω_k, i_k, ṙ_k, r ḟ_k).
  const double mrt = rl * (1.0 - 1.5 * temp2 * betal * con41) + 0.5 * temp1 * x1mth2 * cos2u;
  su = su - 0.25 * temp2 * x7thm1 * sin2u;
  const double xnode = el.node + 1.5 * temp2 * cosip * sin2u;
  const double xinc = el.incl + 1.5 * temp2 * cosip * sinip * cos2u;
  const double mvt = rdotl - nm * temp1 * x1mth2 * sin2u / g.xke;
  const double rvdot = rvdotl + nm * temp1 * (x1mth2 * cos2u + 1.5 * con41) / g.xke;

  // ---- Orientation vectors U (radial) and V (along-track) in TEME.
  const double sinsu = std::sin(su);
  const double cossu = std::cos(su);
  const double snod = std::sin(xnode);
  const double cnod = std::cos(xnode);
  const double sini = std::sin(xinc);
  const double cosi = std::cos(xinc);
  const double xmx = -snod * cosi;
  const double xmy = cnod * cosi;
  const double ux = xmx * sinsu + cnod * cossu;
  const double uy = xmy * sinsu + snod * cossu;
  const double uz = sini * sinsu;
  const double vx = xmx * cossu - cnod * sinsu;
  const double vy = xmy * cossu - snod * sinsu;
  const double vz = sini * cossu;

  // ---- Position (km) and velocity (km/s).
  const double v_km_s_per_unit = g.radius_km * g.xke / 60.0;
  out.state.r_km = Eigen::Vector3d((mrt * ux) * g.radius_km, (mrt * uy) * g.radius_km, (mrt * uz) * g.radius_km);
  out.state.v_km_s =
      Eigen::Vector3d((mvt * ux + rvdot * vx) * v_km_s_per_unit, (mvt * uy + rvdot * vy) * v_km_s_per_unit,
                      (mvt * uz + rvdot * vz) * v_km_s_per_unit);
  if (mrt < 1.0) {
    out.error = kSgp4Decayed;
    out.offending = mrt;
  }
  return out;
}

}  // namespace magrec::sgp4_detail
