// Greenwich mean sidereal time, IAU-82 model, exactly as SGP4 (Vallado's `gstime`) computes it.
//
// UT1 is taken equal to UTC unless a UT1-UTC offset (seconds) is given.
#pragma once

#include "magrec/time/utc_instant.hpp"

namespace magrec {

// GMST in radians, [0, 2π), from a UT1 Julian date in one double, evaluated exactly as
// Vallado's `gstime` (SGP4 uses this form for the epoch's sidereal angle). A single double JD
// resolves only ~40 µs of time, i.e. ~3e-9 rad of GMST.
double gmst_iau82_rad(double jd_ut1);
// The same IAU-82 expression evaluated from a split Julian date without that loss: the 1-day
// periodic term is taken from the fraction of the day, the rest from centuries since J2000.
double gmst_iau82_rad(const JulianDate& jd_ut1);
// GMST in radians at a UTC instant, with UT1 = UTC + dut1_s.
double gmst_iau82_rad(const UtcInstant& t, double dut1_s = 0.0);

}  // namespace magrec
