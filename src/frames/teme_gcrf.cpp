// TEME -> GCRF through ERFA (IAU 2006/2000A, and the classical IAU 1976/1980 chain).
#include "magrec/frames/teme_gcrf.hpp"

#include <erfa.h>

#include "magrec/frames/rotations.hpp"
#include "magrec/time/sidereal.hpp"

namespace magrec {
namespace {

Eigen::Matrix3d from_erfa(const double (&m)[3][3]) {
  Eigen::Matrix3d out;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) out(i, j) = m[i][j];
  return out;
}

// ERFA's R3(a) (eraRz) is the passive rotation: coordinates in a frame turned by +a about z.
Eigen::Matrix3d passive_rz(double angle_rad) { return rotation_z(-angle_rad); }

struct TwoPartDates {
  double utc1, utc2, tt1, tt2, ut11, ut12;
};

TwoPartDates dates(const UtcInstant& t, double dut1_s) {
  const JulianDate jd = t.julian_date();
  const double tt_s = tt_minus_utc_s(t);
  return {jd.whole, jd.fraction, jd.whole, jd.fraction + tt_s / 86400.0, jd.whole, jd.fraction + dut1_s / 86400.0};
}

}  // namespace

double tt_minus_utc_s(const UtcInstant& t) {
  const CalendarTime c = t.calendar();
  const double day_fraction = (c.hour * 3600.0 + c.minute * 60.0 + c.second) / 86400.0;
  double tai_minus_utc_s = 0.0;
  // Status 1 ("dubious year": past the library's release by more than its horizon) still gives
  // the last known value, the best there is; errors (< 0) are dates before 1960, where the
  // rubber-second era gives no single offset: also ERFA's value.
  (void)eraDat(c.year, c.month, c.day, day_fraction, &tai_minus_utc_s);
  return tai_minus_utc_s + 32.184;
}

Eigen::Matrix3d teme_to_gcrf(const UtcInstant& t, double dut1_s) {
  const TwoPartDates d = dates(t, dut1_s);
  double c2i[3][3];
  eraC2i06a(d.tt1, d.tt2, c2i);
  // magrec's GMST (time/sidereal.hpp, SGP4's formula; eraGmst82 is the same IAU-82 expression) so
  // that TEME is exactly the frame of greenwich_to_teme().
  const double gmst82 = gmst_iau82_rad(t, dut1_s);
  const double era = eraEra00(d.ut11, d.ut12);
  return from_erfa(c2i).transpose() * passive_rz(gmst82 - era);
}

Eigen::Matrix3d teme_to_gcrf_iau76_80(const UtcInstant& t) {
  const TwoPartDates d = dates(t, 0.0);  // the chain needs TT only
  double np[3][3], bias[3][3], precession06[3][3], bias_precession06[3][3];
  eraPnm80(d.tt1, d.tt2, np);  // r_true_of_date = NP r_mean_J2000 (IAU 1976 precession, 1980 nutation)
  eraBp00(d.tt1, d.tt2, bias, precession06, bias_precession06);  // only the bias B is used
  // r_TOD = R3(−eqeq) r_TEME: TEME and TOD share the true equator and differ by the equation of
  // the equinoxes; r_meanJ2000 = NPᵀ r_TOD; r_GCRF = Bᵀ r_meanJ2000.
  const double eqeq = eraEqeq94(d.tt1, d.tt2);
  return from_erfa(bias).transpose() * from_erfa(np).transpose() * passive_rz(-eqeq);
}

}  // namespace magrec
