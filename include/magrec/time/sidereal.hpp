// Greenwich mean sidereal time, IAU-82 model, exactly as SGP4 (Vallado's `gstime`) computes it.
//
// UT1 is taken equal to UTC unless a UT1-UTC offset (seconds) is given.
#pragma once

#include "magrec/time/utc_instant.hpp"

namespace magrec {

// GMST in radians, [0, 2π), from a UT1 Julian date (whole + fraction summed as Vallado does).
double gmst_iau82_rad(double jd_ut1);
// GMST in radians at a UTC instant, with UT1 = UTC + dut1_s.
double gmst_iau82_rad(const UtcInstant& t, double dut1_s = 0.0);

}  // namespace magrec
