// The Sun's apparent geocentric direction (ERFA eraEpv00 + eraAb) and the conical Earth shadow.
#include "magrec/environment/sun_shadow.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <numbers>

#include <erfa.h>
#include <erfam.h>

#include "magrec/core/error.hpp"
#include "magrec/frames/teme_gcrf.hpp"

namespace magrec {
namespace {

constexpr double kAu_km = ERFA_DAU / 1000.0;

// The apparent disc radii a (Sun), b (Earth) and their centres' separation c, rad, seen from the
// satellite.
struct Discs {
  double a, b, c;
};

Discs discs(const Eigen::Vector3d& r_sat_km, const Eigen::Vector3d& r_sun_km) {
  const Eigen::Vector3d to_sun = r_sun_km - r_sat_km;
  const double d_sun = to_sun.norm(), d_earth = r_sat_km.norm();
  if (!(d_earth > shadow_model::kEarthRadius_km) || !(d_sun > shadow_model::kSunRadius_km) || !r_sat_km.allFinite() ||
      !r_sun_km.allFinite())
    throw InputError(InputLocation{"<shadow>", 0, "r_sat_km"},
                     "the satellite must be outside the Earth and the Sun, at finite positions");
  const double cos_c = std::clamp(-r_sat_km.dot(to_sun) / (d_earth * d_sun), -1.0, 1.0);
  return {std::asin(shadow_model::kSunRadius_km / d_sun), std::asin(shadow_model::kEarthRadius_km / d_earth),
          std::acos(cos_c)};
}

double fraction_of(const Discs& d) {
  const double a = d.a, b = d.b, c = d.c;
  if (c >= a + b) return 1.0;                      // the discs do not overlap
  if (c <= b - a) return 0.0;                      // the Sun's disc wholly behind the Earth's
  if (c <= a - b) return 1.0 - (b * b) / (a * a);  // the Earth's disc wholly inside the Sun's
  // Overlap of two circles of radii a, b at distance c (flat-sky form; the edges above are exact).
  const double x = (c * c + a * a - b * b) / (2.0 * c);
  const double y = std::sqrt(std::max(0.0, a * a - x * x));
  const double area =
      a * a * std::acos(std::clamp(x / a, -1.0, 1.0)) + b * b * std::acos(std::clamp((c - x) / b, -1.0, 1.0)) - c * y;
  return std::clamp(1.0 - area / (std::numbers::pi * a * a), 0.0, 1.0);
}

// Root of g on [lo, hi] (g(lo), g(hi) of opposite signs) to `tol_s`.
double bisect(const std::function<double(double)>& g, double lo, double hi, double tol_s) {
  double g_lo = g(lo);
  while (hi - lo > tol_s) {
    const double mid = 0.5 * (lo + hi);
    const double g_mid = g(mid);
    if ((g_mid > 0) == (g_lo > 0)) {
      lo = mid;
      g_lo = g_mid;
    } else {
      hi = mid;
    }
  }
  return 0.5 * (lo + hi);
}

}  // namespace

SunDirection sun_direction(const UtcInstant& t, double dut1_s) {
  const JulianDate jd = t.julian_date();
  const double tdb2 = jd.fraction + tt_minus_utc_s(t) / 86400.0;  // TDB = TT within 2 ms
  double pvh[2][3], pvb[2][3];
  (void)eraEpv00(jd.whole, tdb2, pvh, pvb);  // status 1: outside 1900-2100, still the best estimate
  const Eigen::Vector3d earth_helio_au(pvh[0][0], pvh[0][1], pvh[0][2]);
  const double distance_au = earth_helio_au.norm();
  double natural[3], apparent[3], v_c[3];
  for (int i = 0; i < 3; ++i) {
    natural[i] = -earth_helio_au[i] / distance_au;
    v_c[i] = pvb[1][i] * ERFA_AULT / ERFA_DAYSEC;  // barycentric velocity of the geocentre / c
  }
  const double v2 = v_c[0] * v_c[0] + v_c[1] * v_c[1] + v_c[2] * v_c[2];
  eraAb(natural, v_c, distance_au, std::sqrt(1.0 - v2), apparent);
  SunDirection out;
  out.unit_gcrf = Eigen::Vector3d(apparent[0], apparent[1], apparent[2]).normalized();
  out.unit_teme = teme_to_gcrf(t, dut1_s).transpose() * out.unit_gcrf;
  out.distance_km = distance_au * kAu_km;
  return out;
}

double illumination_fraction(const Eigen::Vector3d& r_sat_km, const Eigen::Vector3d& r_sun_km) {
  return fraction_of(discs(r_sat_km, r_sun_km));
}

std::vector<ShadowCrossing> shadow_crossings(const Sgp4& orbit, const UtcInstant& from, const UtcInstant& to,
                                             double scan_step_s, double dut1_s) {
  if (!(scan_step_s > 0) || !std::isfinite(scan_step_s))
    throw InputError(InputLocation{"<shadow>", 0, "scan_step_s"}, "the scan step must be positive and finite");
  const double span_s = to.seconds_since(from);
  std::vector<ShadowCrossing> out;
  if (!(span_s > 0)) return out;
  const auto discs_at = [&](double t_s) {
    const UtcInstant t = from.plus_seconds(t_s);
    const SunDirection sun = sun_direction(t, dut1_s);
    return discs(orbit.propagate(t).r_km, sun.unit_teme * sun.distance_km);
  };
  const auto half_level = [&](double t_s) { return fraction_of(discs_at(t_s)) - 0.5; };
  const auto sunlit_level = [&](double t_s) {  // > 0 in full sunlight
    const Discs d = discs_at(t_s);
    return d.c - (d.a + d.b);
  };
  const auto dark_level = [&](double t_s) {  // < 0 in the umbra
    const Discs d = discs_at(t_s);
    return d.c - (d.b - d.a);
  };
  constexpr double kTolerance_s = 1e-3, kEdgeWindow_s = 600.0;
  // The edge nearest `half` on the side given by `direction` (+1 later, -1 earlier); `half` when
  // the level does not change sign within the window (a graze that misses the umbra).
  const auto edge = [&](const std::function<double(double)>& level, double half, double direction) {
    const double g_half = level(half);
    for (double step = 5.0; step <= kEdgeWindow_s; step += 5.0) {
      const double t = half + direction * step;
      if ((level(t) > 0) != (g_half > 0))
        return direction > 0 ? bisect(level, t - 5.0, t, kTolerance_s) : bisect(level, t, t + 5.0, kTolerance_s);
    }
    return half;
  };
  double t_prev = 0.0, g_prev = half_level(0.0);
  while (t_prev < span_s) {
    const double t_next = std::min(span_s, t_prev + scan_step_s);
    const double g_next = half_level(t_next);
    if ((g_next > 0) != (g_prev > 0)) {
      const double half = bisect(half_level, t_prev, t_next, kTolerance_s);
      ShadowCrossing c;
      c.entering = g_prev > 0;
      c.half = from.plus_seconds(half);
      const double sign = c.entering ? 1.0 : -1.0;
      c.sunlit_edge = from.plus_seconds(edge(sunlit_level, half, -sign));
      c.dark_edge = from.plus_seconds(edge(dark_level, half, sign));
      out.push_back(c);
    }
    t_prev = t_next;
    g_prev = g_next;
  }
  return out;
}

}  // namespace magrec
