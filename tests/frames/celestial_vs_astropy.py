#!/usr/bin/python3
"""Cross-check of magrec's TEME -> GCRF rotation and of its apparent Sun direction against astropy
(Debian's python3-astropy: its TEME frame, the TEME -> ITRS -> CIRS -> GCRS transformation graph, and
get_sun), at dates from 1995 to 2035 and at the SUCHAI-3 session of 2023-09-04.

Offline: astropy's IERS auto-download is off, UT1 - UTC is given to both sides explicitly (so no
IERS-A table is needed) and the polar motion astropy takes from its bundled IERS-B table (or its
default outside it) cancels between TEME -> ITRS and ITRS -> CIRS.

Checks, component by component: |M_magrec - M_astropy| <= 1e-6 for the rotation matrix (it is
~1e-10 in fact; the IAU 1976/1980 chain is printed for information and must stay within 5e-7),
the Sun's direction within 0.01 deg (printed in arcseconds) and its distance within 1e-6.

Usage: celestial_vs_astropy.py --driver PATH/celestial_driver
"""
import argparse
import subprocess
import sys
import warnings

import numpy as np

MATRIX_TOLERANCE = 1e-6
CLASSICAL_TOLERANCE = 5e-7
SUN_TOLERANCE_DEG = 0.01
DISTANCE_RELATIVE_TOLERANCE = 1e-6

CASES = [  # UTC, UT1 - UTC [s]
    ('1995-03-21T06:00:00', 0.0),
    ('2000-01-01T12:00:00', 0.355),
    ('2006-07-15T18:30:00', 0.0),
    ('2013-05-16T20:25:29', -0.2),
    ('2019-12-31T23:59:59', -0.18),
    ('2023-09-04T14:48:23', -0.01),
    ('2023-09-04T16:18:22', 0.0),
    ('2026-12-15T00:00:00', 0.07),
    ('2035-06-30T03:00:00', 0.0),
]


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument('--driver', required=True)
    args = parser.parse_args()

    from astropy.utils import iers
    iers.conf.auto_download = False
    iers.conf.auto_max_age = None
    import astropy.units as u
    from astropy.coordinates import GCRS, TEME, CartesianRepresentation, get_sun
    from astropy.time import Time

    text = ''.join(f'{t} {d}\n' for t, d in CASES)
    out = subprocess.run([args.driver], input=text, capture_output=True, text=True, check=True).stdout
    rows = [np.array([float(x) for x in line.split()]) for line in out.splitlines()]
    if len(rows) != len(CASES):
        print(f'driver printed {len(rows)} lines for {len(CASES)} cases')
        return 1

    failures = 0
    worst_matrix = worst_classical = worst_sun_arcsec = 0.0
    for (iso, dut1), row in zip(CASES, rows):
        m_magrec = row[0:9].reshape(3, 3)
        m_classical = row[9:18].reshape(3, 3)
        sun_gcrf = row[18:21]
        distance_km = row[24]
        with warnings.catch_warnings():
            # Stale or absent IERS tables (polar motion cancels) and ERFA's "dubious year" for
            # dates past the leap-second table's horizon.
            warnings.simplefilter('ignore')
            t = Time(iso, scale='utc')
            t.delta_ut1_utc = dut1
            # Columns of the matrix: the TEME axes (scaled to a LEO radius) carried to GCRS.
            axes = CartesianRepresentation(np.eye(3) * 7000.0 * u.km)
            gcrs = TEME(axes, obstime=t).transform_to(GCRS(obstime=t))
            m_astropy = gcrs.cartesian.xyz.to_value(u.km) / 7000.0
            sun = get_sun(t)
        sun_astropy = sun.cartesian.xyz.to_value(u.km)
        d_matrix = np.abs(m_magrec - m_astropy).max()
        d_classical = np.abs(m_classical - m_astropy).max()
        unit = sun_astropy / np.linalg.norm(sun_astropy)
        angle_deg = np.degrees(np.arctan2(np.linalg.norm(np.cross(unit, sun_gcrf)), unit.dot(sun_gcrf)))
        d_distance = abs(distance_km / np.linalg.norm(sun_astropy) - 1.0)
        worst_matrix = max(worst_matrix, d_matrix)
        worst_classical = max(worst_classical, d_classical)
        worst_sun_arcsec = max(worst_sun_arcsec, angle_deg * 3600.0)
        print(f'{iso} dut1 {dut1:+.3f} s: |dM| {d_matrix:.2e} (IAU-76/80 chain {d_classical:.2e}), '
              f'Sun {angle_deg * 3600.0:.4f} arcsec, distance {d_distance:.1e} relative')
        ok = (d_matrix <= MATRIX_TOLERANCE and d_classical <= CLASSICAL_TOLERANCE and
              angle_deg <= SUN_TOLERANCE_DEG and d_distance <= DISTANCE_RELATIVE_TOLERANCE)
        if not ok:
            failures += 1
            print('  FAILED', file=sys.stderr)
    print(f'worst: TEME->GCRF {worst_matrix:.2e} (IAU 2006/2000A), {worst_classical:.2e} (IAU 1976/1980); '
          f'Sun {worst_sun_arcsec:.4f} arcsec')
    return 1 if failures else 0


if __name__ == '__main__':
    sys.exit(main())
