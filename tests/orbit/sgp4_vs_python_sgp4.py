#!/usr/bin/python3
"""Cross-check of magrec's SGP4/SDP4 against an independent implementation: Debian's python3-sgp4
(Brandon Rhodes' pure-Python translation of Vallado's code; its legacy `sgp4.io.twoline2rv` +
`sgp4.propagation.sgp4` path is pure Python whatever the accelerated module does).

Draws (element set, time, gravity model, operation mode) at random with a fixed seed from the
33 sets of SGP4-VER.TLE, the synthetic sets of sgp4_extra.tle (LEO, sun-synchronous 97.5 deg,
ISS-like 51.6 deg, Molniya, GEO, GPS, GTO, low perigee, e = 0, retrograde, ...) and the Aist-like
example, runs magrec's `sgp4_driver` on all of them, and compares TEME position (km) and velocity
(km/s) component by component: |dr| <= 1e-6 km, |dv| <= 1e-8 km/s. Where python-sgp4 reports an
error, magrec must report the same error code.

Usage: sgp4_vs_python_sgp4.py --driver PATH/sgp4_driver --data tests/data/orbit
"""
import argparse
import os
import random
import subprocess
import sys
import tempfile

from sgp4 import earth_gravity, io
from sgp4.api import accelerated
from sgp4.propagation import sgp4 as python_sgp4

POSITION_TOLERANCE_KM = 1e-6
VELOCITY_TOLERANCE_KM_S = 1e-8
MIN_COMPARED_STATES = 200
SEED = 20130516

GRAVITY = {'wgs72': earth_gravity.wgs72, 'wgs84': earth_gravity.wgs84,
           'wgs72old': earth_gravity.wgs72old}


def read_sets(path, label):
    """Element-line pairs of a TLE file (title and '#' lines skipped), with their time ranges."""
    with open(path) as f:
        lines = [line.rstrip('\r\n') for line in f]
    sets = []
    for i, line in enumerate(lines):
        if line.startswith('1 ') and i + 1 < len(lines) and lines[i + 1].startswith('2 '):
            line2 = lines[i + 1]
            extra = line2[69:].split()
            sets.append({'line1': line.rstrip(), 'line2': line2.rstrip(), 'label': label,
                         'range': tuple(float(x) for x in extra) if len(extra) == 3 else None})
    return sets


def draw_time(rng, tle_set, deep_space):
    if tle_set['range'] is not None:  # verification set: inside its published range
        start, stop, _ = tle_set['range']
        return rng.uniform(min(start, stop), max(start, stop))
    if deep_space and rng.random() < 0.3:  # long spans exercise the resonance integrator
        return rng.uniform(-43200.0, 43200.0)
    return rng.uniform(-4320.0, 14400.0)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument('--driver', required=True)
    parser.add_argument('--data', required=True)
    args = parser.parse_args()

    sets = (read_sets(os.path.join(args.data, 'SGP4-VER.TLE'), 'verification') +
            read_sets(os.path.join(args.data, 'sgp4_extra.tle'), 'synthetic') +
            read_sets(os.path.join(args.data, 'aist-2013-05-16-synthetic.tle'), 'aist'))
    assert len(sets) >= 50, len(sets)

    # Python reference objects, one per (set, gravity, mode).
    # python-sgp4 records a failure of its initialising call at t = 0 in satrec.error.
    satrecs = {}
    init_errors = {}

    def satrec(index, gravity, mode):
        key = (index, gravity, mode)
        if key not in satrecs:
            s = sets[index]
            satrecs[key] = io.twoline2rv(s['line1'], s['line2'], GRAVITY[gravity], opsmode=mode)
            init_errors[key] = satrecs[key].error
        return satrecs[key]

    rng = random.Random(SEED)
    requests = []
    for index in range(len(sets)):  # the epoch of every set, then random draws
        requests.append((index, 'wgs72', 'i', 0.0))
    draws_per_set = 8
    for index in list(range(len(sets))) * draws_per_set + [rng.randrange(len(sets)) for _ in range(200)]:
        gravity = rng.choices(['wgs72', 'wgs84', 'wgs72old'], weights=[0.45, 0.45, 0.10])[0]
        mode = rng.choice(['i', 'a'])
        deep = (2 * 3.141592653589793 / satrec(index, gravity, mode).no) >= 225.0
        requests.append((index, gravity, mode, draw_time(rng, sets[index], deep)))

    with tempfile.TemporaryDirectory() as tmp:
        tle_path = os.path.join(tmp, 'all.tle')
        with open(tle_path, 'w') as f:
            for s in sets:
                f.write(s['line1'] + '\n' + s['line2'] + '\n')
        request_text = ''.join('%d %s %s %.17g\n' % r for r in requests)
        run = subprocess.run([args.driver, tle_path], input=request_text, capture_output=True,
                             text=True, check=False)
    if run.returncode != 0:
        print('sgp4_driver failed:', run.stderr)
        return 1
    outputs = run.stdout.splitlines()
    if len(outputs) != len(requests):
        print('expected %d output lines, got %d' % (len(requests), len(outputs)))
        return 1

    failures = []
    compared = 0
    errors_agreed = 0
    max_dr = max_dv = 0.0
    worst = None
    for (index, gravity, mode, minutes), output in zip(requests, outputs):
        fields = output.split()
        assert int(fields[0]) == index
        s = satrec(index, gravity, mode)
        where = '%s set %d (%s) %s/%s t=%.6f min' % (sets[index]['label'], index,
                                                     sets[index]['line1'][2:7], gravity, mode, minutes)
        init_error = init_errors[(index, gravity, mode)]
        if init_error != 0:
            expected_error = init_error
            r = v = None
        else:
            r, v = python_sgp4(s, minutes)
            expected_error = s.error
        if expected_error != 0:
            if fields[1] != 'error' or int(fields[2]) != expected_error:
                failures.append('%s: python-sgp4 error %d, magrec: %s' % (where, expected_error, output))
            else:
                errors_agreed += 1
            continue
        if fields[1] != 'ok':
            failures.append('%s: python-sgp4 ok, magrec: %s' % (where, output))
            continue
        ours = [float(x) for x in fields[2:8]]
        dr = max(abs(ours[k] - r[k]) for k in range(3))
        dv = max(abs(ours[3 + k] - v[k]) for k in range(3))
        compared += 1
        if dr > max_dr:
            max_dr, worst = dr, where
        max_dv = max(max_dv, dv)
        if dr > POSITION_TOLERANCE_KM or dv > VELOCITY_TOLERANCE_KM_S:
            failures.append('%s: |dr| = %.3g km, |dv| = %.3g km/s' % (where, dr, dv))

    print('python-sgp4 cross-check (sgp4.api.accelerated = %s; legacy pure-Python path used): '
          '%d states compared, %d error cases agreed (codes), seed %d'
          % (accelerated, compared, errors_agreed, SEED))
    print('max |dr| = %.3g km (tolerance %.0e), at %s' % (max_dr, POSITION_TOLERANCE_KM, worst))
    print('max |dv| = %.3g km/s (tolerance %.0e)' % (max_dv, VELOCITY_TOLERANCE_KM_S))
    if compared < MIN_COMPARED_STATES:
        failures.append('only %d states compared (need >= %d)' % (compared, MIN_COMPARED_STATES))
    for f in failures[:40]:
        print('FAIL', f)
    if failures:
        print('%d failures' % len(failures))
        return 1
    return 0


if __name__ == '__main__':
    sys.exit(main())
