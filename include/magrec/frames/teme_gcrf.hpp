// Rotation from TEME (SGP4's frame: true equator, mean equinox of date) to the GCRF (the
// geocentric celestial reference frame, the ICRS axes at the Earth's centre; "J2000" in everyday
// use, to 23 mas the mean equator and equinox of J2000.0), and the time scales it needs. Through
// ERFA (liberfa).
//
// The chain of teme_to_gcrf (the IAU 2006/2000A, CIO-based definition, the one astropy uses):
//   r_PEF  = R3(GMST82(UT1)) r_TEME          TEME is the pseudo-Earth-fixed frame turned back by
//                                            IAU-82 GMST (Vallado et al. 2006, docs/design.md §2);
//   r_CIRS = R3(−ERA(UT1)) r_PEF             the terrestrial intermediate frame taken as PEF
//                                            (polar motion and the TIO locator s' are neglected:
//                                            they cancel between the two Earth-rotation steps);
//   r_GCRF = C(TT)ᵀ r_CIRS                   C = eraC2i06a: frame bias, IAU 2006 precession,
//                                            IAU 2000A nutation, CIO locator s.
// so R = C(TT)ᵀ R3(GMST82 − ERA), R3 the passive (ERFA) rotation about z. The result hardly
// depends on UT1 (GMST and ERA turn together; an UT1 error of 1 s moves R by ~1e-12 rad).
//
// teme_to_gcrf_iau76_80 is the classical chain of Vallado's teme2eci: TEME -> TOD by the equation
// of the equinoxes (IAU 1994, with its kinematic terms, eraEqeq94), TOD -> MOD by the IAU 1980
// nutation, MOD -> mean J2000 by the IAU 1976 precession (eraPnm80), and the frame bias (eraBp00)
// to reach GCRF. It omits the celestial pole offsets (dψ, dε) that IAU 1980 needs; from 1995 to
// 2035 it differs from teme_to_gcrf by 0.07-0.22 µrad (max |ΔM_ij|; 0.15 µrad in 2023), which is
// what choosing one definition of "TEME -> J2000" over the other means.
// teme_to_gcrf agrees with astropy 5.2's TEME -> GCRS to 1e-10 (tests/frames/celestial_vs_astropy.py).
//
// Time scales: TT = UTC + (TAI − UTC) + 32.184 s, TAI − UTC from ERFA's leap-second table; TDB is
// taken as TT (< 2 ms apart). UT1 = UTC + dut1_s.
#pragma once

#include <Eigen/Core>

#include "magrec/time/utc_instant.hpp"

namespace magrec {

// TT − UTC [s] at `t` (TAI − UTC + 32.184). Outside ERFA's table (before 1960 or more than ~5
// years after the library's release) ERFA's value is used as it is.
double tt_minus_utc_s(const UtcInstant& t);

// M with r_gcrf = M r_teme (IAU 2006/2000A, see above).
Eigen::Matrix3d teme_to_gcrf(const UtcInstant& t, double dut1_s = 0.0);

// The same rotation by the classical IAU 1976/1980 chain with the frame bias (see above). It needs
// no UT1: the Earth rotation enters only as GAST − GMST, the equation of the equinoxes.
Eigen::Matrix3d teme_to_gcrf_iau76_80(const UtcInstant& t);

}  // namespace magrec
