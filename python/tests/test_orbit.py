"""magrec.Tle and magrec.propagate against Debian's python3-sgp4 (its pure-Python legacy path, an
independent implementation of Vallado's SGP4): element fields, and TEME position (km) and velocity
(km/s) component by component, |dr| <= 1e-6 km, |dv| <= 1e-8 km/s (the tolerances of
tests/orbit/sgp4_vs_python_sgp4.py)."""
import math

import numpy as np
import pytest
from sgp4 import earth_gravity, io
from sgp4.propagation import sgp4 as python_sgp4

import magrec

POSITION_TOLERANCE_KM = 1e-6
VELOCITY_TOLERANCE_KM_S = 1e-8
# Minutes since epoch, each a whole number of nanoseconds (so that datetime64 times are exact).
MINUTES = np.array([-1440.0, -90.0, 0.0, 7.5, 95.25, 720.0, 4320.0, 10080.0])


def element_sets(data_dir):
    return (magrec.Tle.read(str(data_dir / 'orbit' / 'sgp4_extra.tle'))
            + magrec.Tle.read(str(data_dir / 'orbit' / 'aist-2013-05-16-synthetic.tle')))


def reference_states(tle, minutes, gravity='wgs72', opsmode='i'):
    constants = {'wgs72': earth_gravity.wgs72, 'wgs84': earth_gravity.wgs84}[gravity]
    satrec = io.twoline2rv(tle.line1, tle.line2[:69], constants, opsmode=opsmode)
    r, v = [], []
    for t in minutes:
        ri, vi = python_sgp4(satrec, float(t))
        assert satrec.error == 0, (tle.name, t, satrec.error)
        r.append(ri)
        v.append(vi)
    return satrec, np.array(r), np.array(v)


def assert_states(r, v, r_ref, v_ref, label):
    assert r.shape == r_ref.shape and v.shape == v_ref.shape
    for i in range(r.shape[0]):
        for k in range(3):
            assert abs(r[i, k] - r_ref[i, k]) <= POSITION_TOLERANCE_KM, (label, i, k, r[i, k], r_ref[i, k])
            assert abs(v[i, k] - v_ref[i, k]) <= VELOCITY_TOLERANCE_KM_S, (label, i, k, v[i, k], v_ref[i, k])


def test_fields_match_python_sgp4(data_dir):
    sets = element_sets(data_dir)
    assert len(sets) >= 10
    for tle in sets:
        satrec = io.twoline2rv(tle.line1, tle.line2[:69], earth_gravity.wgs72)
        assert tle.satnum == satrec.satnum
        assert tle.inclination_deg == pytest.approx(math.degrees(satrec.inclo), abs=1e-12)
        assert tle.raan_deg == pytest.approx(math.degrees(satrec.nodeo), abs=1e-12)
        assert tle.arg_perigee_deg == pytest.approx(math.degrees(satrec.argpo), abs=1e-12)
        assert tle.mean_anomaly_deg == pytest.approx(math.degrees(satrec.mo), abs=1e-12)
        assert tle.eccentricity == pytest.approx(satrec.ecco, abs=1e-15)
        assert tle.bstar_per_earth_radius == pytest.approx(satrec.bstar, rel=1e-12)
        # no_kozai is in rad/min: rev/day * 2π / 1440.
        assert tle.mean_motion_rev_per_day * 2 * math.pi / 1440.0 == pytest.approx(satrec.no_kozai, rel=1e-12)
        # Epoch: python-sgp4's Julian date (two doubles) against ours, to 0.1 ms (python-sgp4
        # rounds the epoch: 1.1e-5 s off for the Molniya-like set's 21045.12345678).
        jd_2000 = 2451544.5
        epoch_days = (tle.epoch - np.datetime64('2000-01-01T00:00:00', 'ns')) / np.timedelta64(1, 'D')
        assert epoch_days == pytest.approx((satrec.jdsatepoch - jd_2000) + satrec.jdsatepochF, abs=1e-4 / 86400.0)
        assert tle.epoch_iso.startswith(str(tle.epoch)[:19])


def test_propagate_at_datetime64_times(data_dir):
    for tle in element_sets(data_dir):
        times = tle.epoch + (MINUTES * 60e9).astype('timedelta64[ns]')
        r, v = magrec.propagate(tle, times)
        _, r_ref, v_ref = reference_states(tle, MINUTES)
        assert_states(r, v, r_ref, v_ref, tle.name)


def test_propagate_minutes_gravity_and_opsmode(data_dir):
    for tle in element_sets(data_dir):
        for gravity in ('wgs72', 'wgs84'):
            for opsmode in ('i', 'a'):
                r, v = magrec.propagate_minutes(tle, MINUTES, gravity=gravity, opsmode=opsmode)
                _, r_ref, v_ref = reference_states(tle, MINUTES, gravity, opsmode)
                assert_states(r, v, r_ref, v_ref, (tle.name, gravity, opsmode))


def test_propagate_shapes_and_iso_strings(data_dir):
    tle = element_sets(data_dir)[0]
    r, v = magrec.propagate(tle, tle.epoch_iso)
    assert r.shape == (3,) and v.shape == (3,)
    _, r_ref, v_ref = reference_states(tle, [0.0])
    assert_states(r[None, :], v[None, :], r_ref, v_ref, 'scalar')
    grid = MINUTES.reshape(2, 4)
    r2, v2 = magrec.propagate_minutes(tle, grid)
    assert r2.shape == (2, 4, 3) and v2.shape == (2, 4, 3)
    r1, v1 = magrec.propagate_minutes(tle, MINUTES)
    np.testing.assert_array_equal(r2.reshape(-1, 3), r1)
    np.testing.assert_array_equal(v2.reshape(-1, 3), v1)
