"""magrec.igrf against published IGRF-14 values: the official Fortran igrf14syn's output in
tests/data/field/IGRF14_test_geocentric.txt (the 1912 of its 2000 points up to 2030.0, tolerance 0.05 nT as in
tests/field/test_igrf_reference.cpp) and the geodetic rows of igrf_test_values.csv (with the
tolerance each row states); components compared one by one."""
import csv

import numpy as np
import pytest

import magrec

GEOCENTRIC_TOLERANCE_NT = 0.05


def geocentric_table(data_dir):
    rows = np.loadtxt(data_dir / 'field' / 'IGRF14_test_geocentric.txt')
    assert rows.shape == (2000, 8)
    return rows  # date, r_km, colatitude_deg, east_longitude_deg, X, Y, Z, F (nT)


def test_geocentric_vectorised_against_official_program(data_dir):
    table = geocentric_table(data_dir)
    # The Fortran program extrapolates to 2033; IGRF-14 is defined to 2030.0 only (88 rows after).
    rows = table[table[:, 0] <= 2030.0]
    assert rows.shape == (1912, 8)
    b = magrec.igrf(rows[:, 0], 90.0 - rows[:, 2], rows[:, 3], radius_km=rows[:, 1])
    assert b.shape == (1912, 3)
    for k in range(3):
        worst = np.max(np.abs(b[:, k] - rows[:, 4 + k]))
        assert worst <= GEOCENTRIC_TOLERANCE_NT, ('XYZ'[k], worst)


def test_scalar_call_equals_vectorised(data_dir):
    row = geocentric_table(data_dir)[19]
    b = magrec.igrf(row[0], 90.0 - row[2], row[3], radius_km=row[1])
    assert b.shape == (3,)
    for k in range(3):
        assert abs(b[k] - row[4 + k]) <= GEOCENTRIC_TOLERANCE_NT


def test_broadcasting_one_place_many_dates():
    years = np.array([2000.0, 2010.0, 2020.0])
    b = magrec.igrf(years, 45.0, 10.0, 400.0)
    assert b.shape == (3, 3)
    for i, y in enumerate(years):
        np.testing.assert_array_equal(b[i], magrec.igrf(y, 45.0, 10.0, 400.0))


def test_time_forms_agree():
    # 2027-01-01T00:00:00Z is decimal year 2027.0 exactly; 2020-07-02T00:00:00Z is 183 days into
    # the 366-day year 2020.
    iso = magrec.igrf('2027-01-01T00:00:00Z', -30.0, 200.0, 500.0)
    np.testing.assert_array_equal(iso, magrec.igrf(2027.0, -30.0, 200.0, 500.0))
    dt64 = magrec.igrf(np.datetime64('2020-07-02T00:00:00', 'ns'), 10.0, 20.0, 0.0)
    np.testing.assert_allclose(dt64, magrec.igrf(2020.0 + 183.0 / 366.0, 10.0, 20.0, 0.0), rtol=0, atol=1e-9)


def test_geodetic_rows_of_the_reference_csv(data_dir):
    checked = 0
    with open(data_dir / 'field' / 'igrf_test_values.csv') as f:
        lines = [line for line in f if not line.startswith('#')]
    for row in csv.DictReader(lines):
        if row['coord'] != 'geodetic' or row['model'] != 'IGRF-14':
            continue
        tolerance = float(row['source_tolerance'].split('=')[1].split()[0])
        lat = 90.0 - float(row['colat_deg']) if row['colat_deg'] else float(row['lat_deg'])
        b = magrec.igrf(float(row['date_dec_year']), lat, float(row['lon_deg']), float(row['alt_km']))
        for k, name in enumerate(('X_nT', 'Y_nT', 'Z_nT')):
            assert abs(b[k] - float(row[name])) <= tolerance, (row['source'], name, b[k], row[name])
        checked += 1
    assert checked >= 5


def test_out_of_range_date_is_input_error():
    with pytest.raises(magrec.InputError, match='outside'):
        magrec.igrf(2031.0, 0.0, 0.0, 400.0)
    with pytest.raises(ValueError):
        magrec.igrf(2020.0, 95.0, 0.0, 400.0)
    # One bad element in an array fails the whole call, naming the element.
    with pytest.raises(magrec.InputError, match=r'lat_deg\[1\]'):
        magrec.igrf(2020.0, [10.0, float('nan')], 0.0, 400.0)
