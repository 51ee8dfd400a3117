"""A blind fit of the bundled example (examples/aist-2013-05-16, simulated) through the Python module
against `magrec fit` on the same files: report.json byte for byte, every parameter, sigma, the
covariance and the initial state compared number by number with ==; the motion against motion.csv
to the digits the CSV prints; attitude_at() at the sample times against the motion at the samples.
The two fits run once for the module (each takes ~4-8 s in Release)."""
import _thread
import csv
import json
import math
import subprocess
import threading
import time

import numpy as np
import pytest

import magrec

# attitude_at integrates again on other output times: the step sequence is the same, the states at
# a sample equal the fit's to ~1e-12 (tests/io/test_motion_frames.cpp); 1e-10 leaves room.
DENSE_OUTPUT_TOLERANCE = 1e-10


@pytest.fixture(scope='module')
def fits(example_dir, cli, tmp_path_factory):
    session_dir = example_dir / 'session'
    tle, measurements = str(session_dir / 'satellite.tle'), str(session_dir / 'measurements.csv')
    out = tmp_path_factory.mktemp('cli-fit')
    started = time.perf_counter()
    run = subprocess.run([cli, '--quiet', 'fit', '--tle', tle, '--measurements', measurements, '--out', str(out),
                          '--no-plot'], capture_output=True, text=True, timeout=300)
    cli_s = time.perf_counter() - started
    assert run.returncode == 0, run.stderr
    session = magrec.Session.from_files(measurements=measurements, tle=tle)
    started = time.perf_counter()
    result = magrec.fit(session)
    python_s = time.perf_counter() - started
    print(f'\nblind fit of the example: CLI {cli_s:.2f} s (process), Python {python_s:.2f} s (magrec.fit)')
    return {'result': result, 'session': session, 'out': out,
            'report': json.loads((out / 'report.json').read_text())}


def test_report_json_is_the_cli_text(fits):
    assert fits['result'].report_json() == (fits['out'] / 'report.json').read_text()


def test_parameters_to_the_last_digit(fits):
    result, report = fits['result'], fits['report']
    assert sorted(result.parameters) == sorted(report['parameters'])  # the report's keys are sorted
    for name, expected in report['parameters'].items():
        value, sigma, unit = result.parameters[name]
        assert value == expected['value'], name
        assert sigma == expected['sigma'], name  # both None for a fixed parameter
        assert unit == expected['unit'], name
        assert not result.parameters[name].fixed
    assert result.sigma_nT == report['sigma_nT']
    assert result.bias_nT.tolist() == report['bias_nT']
    assert result.N == report['N'] and result.converged == report['converged']
    assert result.iterations == report['iterations']
    state = result.initial_state
    for key in ('t1', 'omega_rad_s', 'quaternion', 'omega_sigma_rad_s'):
        assert state[key] == report['initial_state'][key], key
    assert str(result.t1).startswith(report['t1'][:19])


def test_covariance_to_the_last_digit(fits):
    result, report = fits['result'], fits['report']
    assert result.parameter_order == report['parameter_order']
    k = len(report['parameter_order'])
    assert result.covariance.shape == (k, k) and result.correlation.shape == (k, k)
    for i in range(k):
        for j in range(k):
            assert result.covariance[i, j] == report['covariance'][i][j], (i, j)
            assert result.correlation[i, j] == report['correlation'][i][j], (i, j)


def test_diagnostics(fits):
    result, report = fits['result'], fits['report']
    d = result.diagnostics
    for key, value in report['diagnostics'].items():
        assert d[key] == value, key
    assert d['verdict'] == 'good' and not result.suspect
    assert d['sigma_fit_nT'] == report['sigma_nT']
    assert d['sigma_noise_nT'] == report['diagnostics']['noise_nT']['value']


def test_motion_equals_motion_csv(fits):
    motion = fits['result'].motion
    with open(fits['out'] / 'motion.csv') as f:
        rows = list(csv.DictReader(f))
    n = len(rows)
    assert all(len(column) == n for column in motion.values())
    assert n == fits['report']['N']
    # The CSV prints q with 12 decimals, omega (deg/s) with 9, angles (deg) with 6, fields with 3.
    checks = [('q0', 'q0', 1.0, 12), ('q3', 'q3', 1.0, 12), ('omega1_rad_s', 'omega1', math.degrees(1), 9),
              ('omega3_rad_s', 'omega3', math.degrees(1), 9), ('theta_rad', 'theta', math.degrees(1), 6),
              ('delta_rad', 'delta', math.degrees(1), 6), ('h2_model_nT', 'h2_model', 1.0, 3),
              ('res3_nT', 'res3', 1.0, 3), ('q_gcrf1', 'q_gcrf1', 1.0, 12), ('q_lvlh2', 'q_lvlh2', 1.0, 12)]
    for key, column, scale, decimals in checks:
        for k in range(n):
            assert f'{motion[key][k] * scale:.{decimals}f}' == rows[k][column], (key, k)
    times = np.array([np.datetime64(r['time'].rstrip('Z'), 'ns') for r in rows])
    assert (motion['time'] == times).all()
    assert motion['t_s'][0] == 0.0


def test_attitude_at_the_samples_equals_the_motion(fits):
    result = fits['result']
    motion = result.motion
    # Every 7th sample, shuffled and with a repeat, as datetime64.
    picked = np.arange(0, len(motion['time']), 7)
    order = np.random.default_rng(1).permutation(np.concatenate([picked, picked[:3]]))
    at = result.attitude_at(motion['time'][order])
    assert set(at) == set(motion) - {'h1_model_nT', 'h2_model_nT', 'h3_model_nT', 'res1_nT', 'res2_nT', 'res3_nT'}
    assert (at['time'] == motion['time'][order]).all()
    for key in at:
        if key == 'time':
            continue
        difference = np.abs(at[key] - motion[key][order])
        assert np.nanmax(difference) <= DENSE_OUTPUT_TOLERANCE, (key, np.nanmax(difference))
    # ISO strings and unix seconds name the same instants.
    iso = [str(t) + 'Z' for t in motion['time'][:3]]
    unix_s = (motion['time'][:3] - np.datetime64('1970-01-01T00:00:00', 'ns')) / np.timedelta64(1, 's')
    np.testing.assert_array_equal(result.attitude_at(iso)['q1'], result.attitude_at(unix_s)['q1'])


def test_attitude_at_refuses_times_outside_the_session(fits):
    result = fits['result']
    with pytest.raises(magrec.InputError, match=r'times\[1\]: .* is outside the fitted session'):
        result.attitude_at([str(result.t1) + 'Z', '2013-05-17T12:00:00Z'])


def test_gil_released_during_a_fit(fits):
    # While a fit (max_iterations=0: a fraction of a second) runs in a thread, this thread keeps running.
    session, result = fits['session'], fits['result']
    ticks = 0
    worker = threading.Thread(target=lambda: magrec.fit(session, initial=result, max_iterations=0))
    worker.start()
    while worker.is_alive():
        ticks += 1
        time.sleep(0.001)
    worker.join()
    assert ticks > 5


def test_ctrl_c_stops_a_blind_fit(fits):
    # A simulated Ctrl-C 0.3 s into the example's search (which takes seconds) stops it at the next
    # stage with KeyboardInterrupt; the session stays usable.
    timer = threading.Timer(0.3, _thread.interrupt_main)
    started = time.perf_counter()
    timer.start()
    returned = False
    with pytest.raises(KeyboardInterrupt):
        magrec.fit(fits['session'])
        returned = True
        time.sleep(5)  # the interrupt would land here had the fit ended first
    assert not returned and time.perf_counter() - started < 3.0
    assert magrec.fit(fits['session'], initial=fits['result'], max_iterations=0).N == fits['result'].N


def test_write_gives_the_cli_files(fits, tmp_path):
    # plot() is write() and then python/magrec_plot.py: the notebook runs it (4 s of drawing, once).
    fits['result'].write(tmp_path / 'out')
    for name in ('report.json', 'motion.csv'):
        assert (tmp_path / 'out' / name).read_text() == (fits['out'] / name).read_text(), name


# Options given to fit() and Session.from_files give the report of the same `magrec fit` options,
# byte for byte (a 5-min session from its truth: no search, a fraction of a second each).
OPTION_CASES = [
    ([], {}, {}),
    (['--fix', 'lambda=1.226,mu'], {}, {'fix': {'lambda': 1.226, 'mu': None}}),
    (['--fix', 'gamma,alpha,beta'], {}, {'fix': ['gamma', 'alpha', 'beta']}),
    (['--robust', 'huber'], {}, {'robust': 'huber'}),
    (['--robust', 'cauchy', '--robust-scale', '1500'], {}, {'robust': 'cauchy', 'robust_scale_nT': 1500.0}),
    (['--calibration', 'scale', '--bias-drift'], {}, {'calibration': 'scale', 'bias_drift': True}),
    (['--from', '2013-05-16T20:26:00Z', '--to', '2013-05-16T20:29:30.5Z'],
     {'from_': '2013-05-16T20:26:00Z', 'to': np.datetime64('2013-05-16T20:29:30.500', 'ns')}, {}),
    (['--max-iterations', '3', '--keep-outliers'], {}, {'max_iterations': 3, 'keep_outliers': True}),
    (['--inertia-kg-m2', '0.03', '--fix', 'm3=0.0018'], {}, {'inertia_kg_m2': 0.03, 'fix': {'m3': 0.0018}}),
    (['--inertia-kg-m2', '0.03,0.0337,0.0245'], {}, {'inertia_kg_m2': [0.03, 0.0337, 0.0245]}),
    (['--torque-axis', '2', '--torque-rate'], {}, {'torque_axis': 2, 'torque_rate': True}),
]


def test_physical_quantities_in_si(data_dir):
    # .physical: m = 1000 I1 p [A m^2] with sigma scaled alike, I3 = I1 / lambda; None without the inertia.
    good = data_dir / 'bad' / 'good'
    session = magrec.Session.from_files(measurements=str(good / 'short.csv'), tle=str(good / 'satellite.tle'))
    result = magrec.fit(session, initial=str(good / 'truth.json'), inertia_kg_m2=0.03)
    physical, parameters = result.physical, result.parameters
    assert physical['I1'].fixed and physical['I1'].value == 0.03 and physical['I1'].unit == 'kg m^2'
    for i in (1, 2, 3):
        m, p = physical[f'm{i}'], parameters[f'p{i}']
        assert m.unit == 'A m^2'
        assert m.value == pytest.approx(30.0 * p.value, rel=1e-14)
        assert m.sigma == pytest.approx(30.0 * p.sigma, rel=1e-12)
    assert physical['I3'].value == pytest.approx(0.03 / parameters['lambda'].value, rel=1e-14)
    assert result.report()['physical']['m1']['value'] == physical['m1'].value
    assert magrec.fit(session, initial=str(good / 'truth.json')).physical is None
    with pytest.raises(magrec.InputError, match='principal moments'):
        magrec.fit(session, initial=str(good / 'truth.json'), inertia_kg_m2=[0.03, 0.01, 0.01])
    with pytest.raises(magrec.InputError, match='needs the moment of inertia I1'):
        magrec.fit(session, initial=str(good / 'truth.json'), fix={'m1': 0.01})


@pytest.mark.parametrize('cli_options,session_options,fit_options', OPTION_CASES)
def test_options_as_on_the_command_line(cli, data_dir, tmp_path, cli_options, session_options, fit_options):
    good = data_dir / 'bad' / 'good'
    tle, measurements, truth = str(good / 'satellite.tle'), str(good / 'short.csv'), str(good / 'truth.json')
    run = subprocess.run([cli, '--quiet', 'fit', '--tle', tle, '--measurements', measurements, '--initial', truth,
                          '--out', str(tmp_path), '--no-plot', *cli_options], capture_output=True, text=True, timeout=60)
    assert run.returncode in (0, 1, 4), run.stderr
    session = magrec.Session.from_files(measurements=measurements, tle=tle, **session_options)
    result = magrec.fit(session, initial=truth, **fit_options)
    assert result.report_json() == (tmp_path / 'report.json').read_text()
    # The same start given as a dict, or as the Reconstruction it produced, is the same start; the
    # grid of --step and the AEM of --aem from write().
    if not cli_options:
        grid = subprocess.run([cli, '--quiet', 'fit', '--tle', tle, '--measurements', measurements, '--initial',
                               truth, '--out', str(tmp_path / 'grid'), '--no-plot', '--step', '7.5', '--aem',
                               str(tmp_path / 'grid.aem'), '--frame', 'GCRF'], capture_output=True, text=True, timeout=60)
        assert grid.returncode in (0, 4), grid.stderr
        result.write(tmp_path / 'py-grid', step_s=7.5, aem=tmp_path / 'py.aem', frame='GCRF')
        for name in ('report.json', 'motion.csv', 'motion-grid.csv'):
            assert (tmp_path / 'py-grid' / name).read_text() == (tmp_path / 'grid' / name).read_text(), name
        # The AEM differs in its CREATION_DATE line only.
        def body(path):
            return [line for line in path.read_text().splitlines() if not line.startswith('CREATION_DATE')]
        assert body(tmp_path / 'py.aem') == body(tmp_path / 'grid.aem')
        again = magrec.fit(session, initial=json.loads(open(truth).read()))
        from_dict, from_path = again.report(), result.report()
        # report.json records where the start came from: the dict by its own bytes, as "<initial>".
        initial = [f for f in from_dict.pop('inputs') if f['role'] == 'initial']
        assert [f['path'] for f in initial] == ['<initial>'] and len(initial[0]['sha256']) == 64
        from_path.pop('inputs')
        assert from_dict == from_path
        from_result = magrec.fit(session, initial=result, max_iterations=0)
        assert from_result.parameters['lambda'].value == result.parameters['lambda'].value


def test_search_options_as_on_the_command_line(cli, data_dir, tmp_path):
    # A blind fit of the 5-min session with the search's options: its report, rounds and seeds included.
    good = data_dir / 'bad' / 'good'
    tle, measurements = str(good / 'satellite.tle'), str(good / 'short.csv')
    run = subprocess.run([cli, '--quiet', 'fit', '--tle', tle, '--measurements', measurements, '--out', str(tmp_path),
                          '--no-plot', '--seed', '3', '--search-rounds', '1', '--threads', '2'],
                         capture_output=True, text=True, timeout=120)
    assert run.returncode in (0, 4), run.stderr
    session = magrec.Session.from_files(measurements=measurements, tle=tle)
    result = magrec.fit(session, seed=3, search_rounds=1, threads=2)
    assert result.report_json() == (tmp_path / 'report.json').read_text()
    assert result.report()['search']['rounds'][0]['seed'] == 3
