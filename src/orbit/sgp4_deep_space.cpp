// SDP4 deep-space terms: lunar-solar secular rates and long-period periodics, and the 12-hour and
// 24-hour geopotential resonance integrator (STR#3 §10 DEEP: DSCOM/DPINIT, DPSEC, DPPER; Vallado
// et al. 2006 dscom, dsinit, dspace, dpper).
//
// Units: Earth radii, minutes, radians. The sun and moon are given by fixed mean orbits whose
// constants (eccentricities 0.01675 and 0.05490, mean motions 1.19459e-5 and 1.5835218e-4 rad/min,
// the lunar node and perigee series) are those of STR#3.
#include <cmath>

#include "orbit/sgp4_internal.hpp"

namespace magrec::sgp4_detail {
namespace {

// ---- Constants of the solar and lunar theories (STR#3 §10).
constexpr double kSolarEccentricity = 0.01675;           // zes
constexpr double kLunarEccentricity = 0.05490;           // zel
constexpr double kSolarMeanMotion = 1.19459e-5;          // zns [rad/min]
constexpr double kLunarMeanMotion = 1.5835218e-4;        // znl [rad/min]
constexpr double kSolarPerturbationCoef = 2.9864797e-6;  // c1ss
constexpr double kLunarPerturbationCoef = 4.7968065e-7;  // c1l
constexpr double kSinObliquity = 0.39785416;             // zsinis (sin ε of the ecliptic)
constexpr double kCosObliquity = 0.91744867;             // zcosis
constexpr double kCosSolarPerigee = 0.1945905;           // zcosgs
constexpr double kSinSolarPerigee = -0.98088458;         // zsings

// ---- Resonance constants (STR#3 §10 DPINIT / DPSEC).
constexpr double kEarthRotation = 4.37526908801129966e-3;  // rptim, rad/min (7.29211514668855e-5 rad/s)
constexpr double kQ22 = 1.7891679e-6, kQ31 = 2.1460748e-6, kQ33 = 2.2123015e-7;
constexpr double kRoot22 = 1.7891679e-6, kRoot32 = 3.7393792e-7, kRoot44 = 7.3636953e-9;
constexpr double kRoot52 = 1.1428639e-7, kRoot54 = 2.1765803e-9;
constexpr double kFasx2 = 0.13130908, kFasx4 = 2.8843198, kFasx6 = 0.37448087;  // λ31, λ22, λ33
constexpr double kG22 = 5.7686396, kG32 = 0.95240898, kG44 = 1.8014998;
constexpr double kG52 = 1.0508330, kG54 = 4.4108898;
constexpr double kStep_min = 720.0;            // integrator step
constexpr double kHalfStepSquared = 259200.0;  // step² / 2

// Inclination below 3 deg (or above 177 deg): the lunar-solar node rate is set to zero.
constexpr double kLowInclination = 5.2359877e-2;

// Orientation of one perturbing body's orbit relative to the satellite's (STR#3: the quantities
// cos g, sin g (body perigee), cos I, sin I (body orbit inclination) and cos h, sin h (node of the
// body orbit measured from the satellite's node), and the perturbation scale C).
struct BodyGeometry {
  double cos_g, sin_g, cos_i, sin_i, cos_h, sin_h, scale;
};

// Intermediate third-body coefficients (Vallado s1..s7, z1..z33 for the moon; ss*, sz* for the sun).
struct BodyTerms {
  double s1, s2, s3, s4, s5, s6, s7;
  double z1, z2, z3, z11, z12, z13, z21, z22, z23, z31, z32, z33;
};

// Satellite quantities that enter the third-body expansion.
struct SatelliteAngles {
  double sinim, cosim, sinomm, cosomm, emsq, betasq, rtemsq, em, xnoi;
};

BodyTerms third_body_terms(const BodyGeometry& b, const SatelliteAngles& s) {
  // Direction cosines of the satellite's perigee/normal axes in the body's orbit frame.
  const double a1 = b.cos_g * b.cos_h + b.sin_g * b.cos_i * b.sin_h;
  const double a3 = -b.sin_g * b.cos_h + b.cos_g * b.cos_i * b.sin_h;
  const double a7 = -b.cos_g * b.sin_h + b.sin_g * b.cos_i * b.cos_h;
  const double a8 = b.sin_g * b.sin_i;
  const double a9 = b.sin_g * b.sin_h + b.cos_g * b.cos_i * b.cos_h;
  const double a10 = b.cos_g * b.sin_i;
  const double a2 = s.cosim * a7 + s.sinim * a8;
  const double a4 = s.cosim * a9 + s.sinim * a10;
  const double a5 = -s.sinim * a7 + s.cosim * a8;
  const double a6 = -s.sinim * a9 + s.cosim * a10;

  const double x1 = a1 * s.cosomm + a2 * s.sinomm;
  const double x2 = a3 * s.cosomm + a4 * s.sinomm;
  const double x3 = -a1 * s.sinomm + a2 * s.cosomm;
  const double x4 = -a3 * s.sinomm + a4 * s.cosomm;
  const double x5 = a5 * s.sinomm;
  const double x6 = a6 * s.sinomm;
  const double x7 = a5 * s.cosomm;
  const double x8 = a6 * s.cosomm;

  BodyTerms t{};
  t.z31 = 12.0 * x1 * x1 - 3.0 * x3 * x3;
  t.z32 = 24.0 * x1 * x2 - 6.0 * x3 * x4;
  t.z33 = 12.0 * x2 * x2 - 3.0 * x4 * x4;
  t.z1 = 3.0 * (a1 * a1 + a2 * a2) + t.z31 * s.emsq;
  t.z2 = 6.0 * (a1 * a3 + a2 * a4) + t.z32 * s.emsq;
  t.z3 = 3.0 * (a3 * a3 + a4 * a4) + t.z33 * s.emsq;
  t.z11 = -6.0 * a1 * a5 + s.emsq * (-24.0 * x1 * x7 - 6.0 * x3 * x5);
  t.z12 = -6.0 * (a1 * a6 + a3 * a5) + s.emsq * (-24.0 * (x2 * x7 + x1 * x8) - 6.0 * (x3 * x6 + x4 * x5));
  t.z13 = -6.0 * a3 * a6 + s.emsq * (-24.0 * x2 * x8 - 6.0 * x4 * x6);
  t.z21 = 6.0 * a2 * a5 + s.emsq * (24.0 * x1 * x5 - 6.0 * x3 * x7);
  t.z22 = 6.0 * (a4 * a5 + a2 * a6) + s.emsq * (24.0 * (x2 * x5 + x1 * x6) - 6.0 * (x4 * x7 + x3 * x8));
  t.z23 = 6.0 * a4 * a6 + s.emsq * (24.0 * x2 * x6 - 6.0 * x4 * x8);
  t.z1 = t.z1 + t.z1 + s.betasq * t.z31;
  t.z2 = t.z2 + t.z2 + s.betasq * t.z32;
  t.z3 = t.z3 + t.z3 + s.betasq * t.z33;
  t.s3 = b.scale * s.xnoi;
  t.s2 = -0.5 * t.s3 / s.rtemsq;
  t.s4 = t.s3 * s.rtemsq;
  t.s1 = -15.0 * s.em * t.s4;
  t.s5 = x1 * x3 + x2 * x4;
  t.s6 = x2 * x3 + x1 * x4;
  t.s7 = x2 * x4 - x1 * x3;
  return t;
}

// Long-period periodic coefficients of one body (end of DSCOM).
BodyPeriodics periodic_coefficients(const BodyTerms& t, double emsq, double body_eccentricity) {
  BodyPeriodics p;
  p.e2 = 2.0 * t.s1 * t.s6;
  p.e3 = 2.0 * t.s1 * t.s7;
  p.i2 = 2.0 * t.s2 * t.z12;
  p.i3 = 2.0 * t.s2 * (t.z13 - t.z11);
  p.l2 = -2.0 * t.s3 * t.z2;
  p.l3 = -2.0 * t.s3 * (t.z3 - t.z1);
  p.l4 = -2.0 * t.s3 * (-21.0 - 9.0 * emsq) * body_eccentricity;
  p.gh2 = 2.0 * t.s4 * t.z32;
  p.gh3 = 2.0 * t.s4 * (t.z33 - t.z31);
  p.gh4 = -18.0 * t.s4 * body_eccentricity;
  p.h2 = -2.0 * t.s2 * t.z22;
  p.h3 = -2.0 * t.s2 * (t.z23 - t.z21);
  return p;
}

// Secular rates of e, i, M, (ω+Ω cos i) and Ω sin i caused by one body (DSINIT).
struct BodyRates {
  double e, i, m, gh, h;
};
BodyRates secular_rates(const BodyTerms& t, double body_mean_motion, double emsq) {
  BodyRates r{};
  r.e = t.s1 * body_mean_motion * t.s5;
  r.i = t.s2 * body_mean_motion * (t.z11 + t.z13);
  r.m = -body_mean_motion * t.s3 * (t.z1 + t.z3 - 14.0 - 6.0 * emsq);
  r.gh = t.s4 * body_mean_motion * (t.z31 + t.z33 - 6.0);
  r.h = -body_mean_motion * t.s2 * (t.z21 + t.z23);
  return r;
}

// Contribution of one body to the long-period periodics at time t (DPPER).
struct BodyPerturbation {
  double e, i, l, gh, h;
};
BodyPerturbation body_perturbation(const BodyPeriodics& p, double mean_motion, double body_eccentricity, double t_min) {
  const double zm = p.mean_anomaly_epoch_rad + mean_motion * t_min;
  const double zf = zm + 2.0 * body_eccentricity * std::sin(zm);  // true anomaly to first order
  const double sinzf = std::sin(zf);
  const double f2 = 0.5 * sinzf * sinzf - 0.25;
  const double f3 = -0.5 * sinzf * std::cos(zf);
  BodyPerturbation d{};
  d.e = p.e2 * f2 + p.e3 * f3;
  d.i = p.i2 * f2 + p.i3 * f3;
  d.l = p.l2 * f2 + p.l3 * f3 + p.l4 * sinzf;
  d.gh = p.gh2 * f2 + p.gh3 * f3 + p.gh4 * sinzf;
  d.h = p.h2 * f2 + p.h3 * f3;
  return d;
}

}  // namespace

void initialize_deep_space(Model& m, const DeepSpaceInitInputs& in) {
  // ---- DSCOM at t = 0: satellite angles and the positions of sun and moon at epoch.
  SatelliteAngles sat{};
  const double snodm = std::sin(m.nodeo);
  const double cnodm = std::cos(m.nodeo);
  sat.sinomm = std::sin(m.argpo);
  sat.cosomm = std::cos(m.argpo);
  sat.sinim = std::sin(m.inclo);
  sat.cosim = std::cos(m.inclo);
  sat.em = m.ecco;
  sat.emsq = sat.em * sat.em;
  sat.betasq = 1.0 - sat.emsq;
  sat.rtemsq = std::sqrt(sat.betasq);
  sat.xnoi = 1.0 / m.no_unkozai;

  // Days since 1900 January 0.5 (the epoch of the lunar series).
  const double day = m.epoch_days_since_1950 + 18261.5;
  // Lunar node Ω_m and the moon's orbit orientation (STR#3 §10).
  const double xnodce = std::fmod(4.5236020 - 9.2422029e-4 * day, kTwoPi);
  const double stem = std::sin(xnodce);
  const double ctem = std::cos(xnodce);
  const double zcosil = 0.91375164 - 0.03568096 * ctem;
  const double zsinil = std::sqrt(1.0 - zcosil * zcosil);
  const double zsinhl = 0.089683511 * stem / zsinil;
  const double zcoshl = std::sqrt(1.0 - zsinhl * zsinhl);
  const double gam = 5.8351514 + 0.0019443680 * day;  // lunar perigee
  double zx = kSinObliquity * stem / zsinil;
  const double zy = zcoshl * ctem + kCosObliquity * zsinhl * stem;
  zx = std::atan2(zx, zy);
  zx = gam + zx - xnodce;
  const double zcosgl = std::cos(zx);
  const double zsingl = std::sin(zx);

  const BodyGeometry sun_geometry{kCosSolarPerigee,      kSinSolarPerigee, kCosObliquity, kSinObliquity, cnodm, snodm,
                                  kSolarPerturbationCoef};
  const BodyGeometry moon_geometry{zcosgl,
                                   zsingl,
                                   zcosil,
                                   zsinil,
                                   zcoshl * cnodm + zsinhl * snodm,
                                   snodm * zcoshl - cnodm * zsinhl,
                                   kLunarPerturbationCoef};
  const BodyTerms sun = third_body_terms(sun_geometry, sat);
  const BodyTerms moon = third_body_terms(moon_geometry, sat);

  m.sun = periodic_coefficients(sun, sat.emsq, kSolarEccentricity);
  m.moon = periodic_coefficients(moon, sat.emsq, kLunarEccentricity);
  m.moon.mean_anomaly_epoch_rad = std::fmod(4.7199672 + 0.22997150 * day - gam, kTwoPi);  // zmol
  m.sun.mean_anomaly_epoch_rad = std::fmod(6.2565837 + 0.017201977 * day, kTwoPi);        // zmos
  // (DPPER at initialisation adds nothing: the periodics are defined to vanish at epoch.)

  // ---- DSINIT: lunar-solar secular rates.
  const double nm = m.no_unkozai;
  const double em = m.ecco;
  const double inclm = m.inclo;
  const bool near_equatorial = inclm < kLowInclination || inclm > kPi - kLowInclination;
  const BodyRates sr = secular_rates(sun, kSolarMeanMotion, sat.emsq);
  const BodyRates lr = secular_rates(moon, kLunarMeanMotion, sat.emsq);
  double shs = near_equatorial ? 0.0 : sr.h;
  if (sat.sinim != 0.0) shs = shs / sat.sinim;
  const double sgs = sr.gh - sat.cosim * shs;
  m.dedt = sr.e + lr.e;
  m.didt = sr.i + lr.i;
  m.dmdt = sr.m + lr.m;
  const double shll = near_equatorial ? 0.0 : lr.h;
  m.domdt = sgs + lr.gh;
  m.dnodt = shs;
  if (sat.sinim != 0.0) {
    m.domdt = m.domdt - sat.cosim / sat.sinim * shll;
    m.dnodt = m.dnodt + shll / sat.sinim;
  }

  // ---- DSINIT: resonance class. 24 h: 0.0034906585 < n < 0.0052359877 rad/min;
  // 12 h: 8.26e-3 <= n <= 9.24e-3 rad/min and e >= 0.5.
  ResonanceTerms& res = m.resonance;
  res.kind = Resonance::kNone;
  if (nm > 0.0034906585 && nm < 0.0052359877) res.kind = Resonance::kOneDay;
  if (nm >= 8.26e-3 && nm <= 9.24e-3 && em >= 0.5) res.kind = Resonance::kHalfDay;
  if (res.kind == Resonance::kNone) return;

  const double theta = std::fmod(m.gsto, kTwoPi);                // Greenwich angle at t = 0
  const double aonv = std::pow(nm / m.gravity.xke, kTwoThirds);  // 1 / a
  const double sinim = sat.sinim;
  const double cosim = sat.cosim;

  if (res.kind == Resonance::kHalfDay) {
    // Eccentricity functions G_lmp(e) fitted by STR#3 for the 12-hour resonance.
    const double cosisq = cosim * cosim;
    const double e = m.ecco;
    const double esq = in.eccsq;
    const double eoc = e * esq;
    const double g201 = -0.306 - (e - 0.64) * 0.440;
    double g211, g310, g322, g410, g422, g520;
    if (e <= 0.65) {
      g211 = 3.616 - 13.2470 * e + 16.2900 * esq;
      g310 = -19.302 + 117.3900 * e - 228.4190 * esq + 156.5910 * eoc;
      g322 = -18.9068 + 109.7927 * e - 214.6334 * esq + 146.5816 * eoc;
      g410 = -41.122 + 242.6940 * e - 471.0940 * esq + 313.9530 * eoc;
      g422 = -146.407 + 841.8800 * e - 1629.014 * esq + 1083.4350 * eoc;
      g520 = -532.114 + 3017.977 * e - 5740.032 * esq + 3708.2760 * eoc;
    } else {
      g211 = -72.099 + 331.819 * e - 508.738 * esq + 266.724 * eoc;
      g310 = -346.844 + 1582.851 * e - 2415.925 * esq + 1246.113 * eoc;
      g322 = -342.585 + 1554.908 * e - 2366.899 * esq + 1215.972 * eoc;
      g410 = -1052.797 + 4758.686 * e - 7193.992 * esq + 3651.957 * eoc;
      g422 = -3581.690 + 16178.110 * e - 24462.770 * esq + 12422.520 * eoc;
      if (e > 0.715) g520 = -5149.66 + 29936.92 * e - 54087.36 * esq + 31324.56 * eoc;
      else g520 = 1464.74 - 4664.75 * e + 3763.64 * esq;
    }
    double g533, g521, g532;
    if (e < 0.7) {
      g533 = -919.22770 + 4988.6100 * e - 9064.7700 * esq + 5542.21 * eoc;
      g521 = -822.71072 + 4568.6173 * e - 8491.4146 * esq + 5337.524 * eoc;
      g532 = -853.66600 + 4690.2500 * e - 8624.7700 * esq + 5341.4 * eoc;
    } else {
      g533 = -37995.780 + 161616.52 * e - 229838.20 * esq + 109377.94 * eoc;
      g521 = -51752.104 + 218913.95 * e - 309468.16 * esq + 146349.42 * eoc;
      g532 = -40023.880 + 170470.89 * e - 242699.48 * esq + 115605.82 * eoc;
    }
    // Inclination functions F_lmp(i).
    const double sini2 = sinim * sinim;
    const double f220 = 0.75 * (1.0 + 2.0 * cosim + cosisq);
    const double f221 = 1.5 * sini2;
    const double f321 = 1.875 * sinim * (1.0 - 2.0 * cosim - 3.0 * cosisq);
    const double f322 = -1.875 * sinim * (1.0 + 2.0 * cosim - 3.0 * cosisq);
    const double f441 = 35.0 * sini2 * f220;
    const double f442 = 39.3750 * sini2 * sini2;
    const double f522 = 9.84375 * sinim *
                        (sini2 * (1.0 - 2.0 * cosim - 5.0 * cosisq) + 0.33333333 * (-2.0 + 4.0 * cosim + 6.0 * cosisq));
    const double f523 = sinim * (4.92187512 * sini2 * (-2.0 - 4.0 * cosim + 10.0 * cosisq) +
                                 6.56250012 * (1.0 + 2.0 * cosim - 3.0 * cosisq));
    const double f542 = 29.53125 * sinim * (2.0 - 8.0 * cosim + cosisq * (-12.0 + 8.0 * cosim + 10.0 * cosisq));
    const double f543 = 29.53125 * sinim * (-2.0 - 8.0 * cosim + cosisq * (12.0 + 8.0 * cosim - 10.0 * cosisq));

    const double xno2 = nm * nm;
    const double ainv2 = aonv * aonv;
    double temp1 = 3.0 * xno2 * ainv2;
    double temp = temp1 * kRoot22;
    res.d2201 = temp * f220 * g201;
    res.d2211 = temp * f221 * g211;
    temp1 = temp1 * aonv;
    temp = temp1 * kRoot32;
    res.d3210 = temp * f321 * g310;
    res.d3222 = temp * f322 * g322;
    temp1 = temp1 * aonv;
    temp = 2.0 * temp1 * kRoot44;
    res.d4410 = temp * f441 * g410;
    res.d4422 = temp * f442 * g422;
    temp1 = temp1 * aonv;
    temp = temp1 * kRoot52;
    res.d5220 = temp * f522 * g520;
    res.d5232 = temp * f523 * g532;
    temp = 2.0 * temp1 * kRoot54;
    res.d5421 = temp * f542 * g521;
    res.d5433 = temp * f543 * g533;
    // Resonance angle λ = M + 2Ω - 2θ and its secular rate minus n.
    res.xlamo = std::fmod(m.mo + m.nodeo + m.nodeo - theta - theta, kTwoPi);
    res.xfact = m.mdot + m.dmdt + 2.0 * (m.nodedot + m.dnodt - kEarthRotation) - m.no_unkozai;
  } else {
    // 24-hour (synchronous) resonance: δ1, δ2, δ3 with G and F functions of e and i.
    const double emsq = sat.emsq;
    const double g200 = 1.0 + emsq * (-2.5 + 0.8125 * emsq);
    const double g310 = 1.0 + 2.0 * emsq;
    const double g300 = 1.0 + emsq * (-6.0 + 6.60937 * emsq);
    const double f220 = 0.75 * (1.0 + cosim) * (1.0 + cosim);
    const double f311 = 0.9375 * sinim * sinim * (1.0 + 3.0 * cosim) - 0.75 * (1.0 + cosim);
    double f330 = 1.0 + cosim;
    f330 = 1.875 * f330 * f330 * f330;
    double del1 = 3.0 * nm * nm * aonv * aonv;
    res.del2 = 2.0 * del1 * f220 * g200 * kQ22;
    res.del3 = 3.0 * del1 * f330 * g300 * kQ33 * aonv;
    del1 = del1 * f311 * g310 * kQ31 * aonv;
    res.del1 = del1;
    // Resonance angle λ = M + Ω + ω - θ and its secular rate minus n.
    res.xlamo = std::fmod(m.mo + m.nodeo + m.argpo - theta, kTwoPi);
    res.xfact = m.mdot + in.xpidot - kEarthRotation + m.dmdt + m.domdt + m.dnodt - m.no_unkozai;
  }
}

void apply_deep_space_secular(const Model& m, double t, MeanElements& el) {
  // Lunar-solar secular terms (DSPACE first part).
  el.ecc = el.ecc + m.dedt * t;
  el.incl = el.incl + m.didt * t;
  el.argp = el.argp + m.domdt * t;
  el.node = el.node + m.dnodt * t;
  el.mean_anomaly = el.mean_anomaly + m.dmdt * t;

  const ResonanceTerms& res = m.resonance;
  if (res.kind == Resonance::kNone) return;

  const double theta = std::fmod(m.gsto + t * kEarthRotation, kTwoPi);
  // Euler-Maclaurin integration of λ (xli) and n (xni) from the epoch in 720-min steps, then a
  // Taylor step of length ft to t. State is local to this call (see sgp4.hpp).
  double atime = 0.0;
  double xni = m.no_unkozai;
  double xli = res.xlamo;
  const double delt = (t > 0.0) ? kStep_min : -kStep_min;
  double xndt = 0.0, xldot = 0.0, xnddt = 0.0, ft = 0.0;
  for (;;) {
    if (res.kind == Resonance::kOneDay) {
      xndt = res.del1 * std::sin(xli - kFasx2) + res.del2 * std::sin(2.0 * (xli - kFasx4)) +
             res.del3 * std::sin(3.0 * (xli - kFasx6));
      xldot = xni + res.xfact;
      xnddt = res.del1 * std::cos(xli - kFasx2) + 2.0 * res.del2 * std::cos(2.0 * (xli - kFasx4)) +
              3.0 * res.del3 * std::cos(3.0 * (xli - kFasx6));
      xnddt = xnddt * xldot;
    } else {
      const double xomi = m.argpo + m.argpdot * atime;
      const double x2omi = xomi + xomi;
      const double x2li = xli + xli;
      xndt = res.d2201 * std::sin(x2omi + xli - kG22) + res.d2211 * std::sin(xli - kG22) +
             res.d3210 * std::sin(xomi + xli - kG32) + res.d3222 * std::sin(-xomi + xli - kG32) +
             res.d4410 * std::sin(x2omi + x2li - kG44) + res.d4422 * std::sin(x2li - kG44) +
             res.d5220 * std::sin(xomi + xli - kG52) + res.d5232 * std::sin(-xomi + xli - kG52) +
             res.d5421 * std::sin(xomi + x2li - kG54) + res.d5433 * std::sin(-xomi + x2li - kG54);
      xldot = xni + res.xfact;
      xnddt = res.d2201 * std::cos(x2omi + xli - kG22) + res.d2211 * std::cos(xli - kG22) +
              res.d3210 * std::cos(xomi + xli - kG32) + res.d3222 * std::cos(-xomi + xli - kG32) +
              res.d5220 * std::cos(xomi + xli - kG52) + res.d5232 * std::cos(-xomi + xli - kG52) +
              2.0 * (res.d4410 * std::cos(x2omi + x2li - kG44) + res.d4422 * std::cos(x2li - kG44) +
                     res.d5421 * std::cos(xomi + x2li - kG54) + res.d5433 * std::cos(-xomi + x2li - kG54));
      xnddt = xnddt * xldot;
    }
    if (std::fabs(t - atime) < kStep_min) {
      ft = t - atime;
      break;
    }
    xli = xli + xldot * delt + xndt * kHalfStepSquared;
    xni = xni + xndt * delt + xnddt * kHalfStepSquared;
    atime = atime + delt;
  }
  const double nm = xni + xndt * ft + xnddt * ft * ft * 0.5;
  const double xl = xli + xldot * ft + xndt * ft * ft * 0.5;
  if (res.kind == Resonance::kOneDay) el.mean_anomaly = xl - el.node - el.argp + theta;
  else el.mean_anomaly = xl - 2.0 * el.node + 2.0 * theta;
  const double dndt = nm - m.no_unkozai;
  el.mean_motion = m.no_unkozai + dndt;
}

void apply_lunar_solar_periodics(const Model& m, double t, MeanElements& el) {
  const BodyPerturbation s = body_perturbation(m.sun, kSolarMeanMotion, kSolarEccentricity, t);
  const BodyPerturbation l = body_perturbation(m.moon, kLunarMeanMotion, kLunarEccentricity, t);
  // The periodics at epoch (peo, pinco, ...) are zero in the 2006 revision, so nothing is subtracted.
  const double pe = s.e + l.e;
  const double pinc = s.i + l.i;
  const double pl = s.l + l.l;
  double pgh = s.gh + l.gh;
  double ph = s.h + l.h;

  el.incl = el.incl + pinc;
  el.ecc = el.ecc + pe;
  const double sinip = std::sin(el.incl);
  const double cosip = std::cos(el.incl);

  // Vallado 2006: the choice between direct application and the Lyddane modification uses the
  // perturbed inclination (GSFC choice), limit 0.2 rad.
  if (el.incl >= 0.2) {
    ph = ph / sinip;
    pgh = pgh - cosip * ph;
    el.argp = el.argp + pgh;
    el.node = el.node + ph;
    el.mean_anomaly = el.mean_anomaly + pl;
    return;
  }
  // Lyddane modification for small inclinations: perturb p = sin i sin Ω, q = sin i cos Ω.
  const bool afspc = m.mode == OpsMode::kAfspc;
  const double sinop = std::sin(el.node);
  const double cosop = std::cos(el.node);
  double alfdp = sinip * sinop;
  double betdp = sinip * cosop;
  const double dalf = ph * cosop + pinc * cosip * sinop;
  const double dbet = -ph * sinop + pinc * cosip * cosop;
  alfdp = alfdp + dalf;
  betdp = betdp + dbet;
  double nodep = std::fmod(el.node, kTwoPi);
  // AFSPC's intrinsic functions returned the node in [0, 2π).
  if (nodep < 0.0 && afspc) nodep = nodep + kTwoPi;
  double xls = el.mean_anomaly + el.argp + cosip * nodep;
  const double dls = pl + pgh - pinc * nodep * sinip;
  xls = xls + dls;
  const double xnoh = nodep;
  nodep = std::atan2(alfdp, betdp);
  if (nodep < 0.0 && afspc) nodep = nodep + kTwoPi;
  // Keep the new node on the same branch as the old one.
  if (std::fabs(xnoh - nodep) > kPi) {
    if (nodep < xnoh) nodep = nodep + kTwoPi;
    else nodep = nodep - kTwoPi;
  }
  el.mean_anomaly = el.mean_anomaly + pl;
  el.argp = xls - el.mean_anomaly - cosip * nodep;
  el.node = nodep;
}

}  // namespace magrec::sgp4_detail
