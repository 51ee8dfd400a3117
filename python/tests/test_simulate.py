"""magrec.simulate against `magrec simulate` on the same case (times exact, readings to the 3 decimals
the CSV keeps, the truth as truth.json has it), a dict case equal to its file, the case reader's
messages for a dict, and simulate -> Session.from_arrays -> fit recovering the truth within 3 sigma
(blind: no initial guess)."""
import json
import subprocess

import numpy as np
import pytest

import magrec

TRUTH_NAMES = ['lambda', 'mu', 'gamma', 'alpha', 'beta', 'p1', 'p2', 'p3']

# A short, quiet session of the example's satellite: 40 min sampled every 8 s (301 samples), so that
# the blind search and fit take about a second.
SHORT_CASE = {
    'satellite': {'tle': '1 39133U 13015D   13136.50000000  .00000500  00000-0  50000-4 0  9992\n'
                         '2 39133  64.8700 123.4567 0009000 200.0000 160.0000 14.98000000  4109'},
    'session': {'t1': '2013-05-16T20:25:29Z', 'span_min': 40.0, 'steps_s': [8.0], 'seed': 7},
    'truth': {'lambda': 1.226, 'mu': 0.306, 'gamma': 0.024, 'alpha': 0.160, 'beta': -0.191,
              'p1': 4.0e-5, 'p2': -2.5e-5, 'p3': 6.0e-5,
              'omega_rad_s': [0.020, -0.035, 0.050], 'quaternion': [0.502519, 0.301511, -0.703526, 0.402015]},
    'noise': {'sigma_nT': 300.0, 'bias_nT': [1200.0, -800.0, 450.0]},
}


def test_simulate_equals_cli(example_dir, cli, tmp_path):
    case = example_dir / 'case.toml'
    run = subprocess.run([cli, '--quiet', 'simulate', '--config', str(case), '--out', str(tmp_path)],
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 0, run.stderr
    sim = magrec.simulate(case)
    rows = np.genfromtxt(tmp_path / 'measurements.csv', delimiter=',', names=True, dtype=None, encoding='utf-8')
    assert len(rows) == len(sim['time']) == sim['h_device_nT'].shape[0]
    times = np.array([np.datetime64(t.rstrip('Z'), 'ns') for t in rows['time']])
    assert (times == sim['time']).all()
    for k, column in enumerate(('h1', 'h2', 'h3')):
        # The CSV rounds to 3 decimals: the unrounded value prints to the same text.
        assert [f'{v:.3f}' for v in sim['h_device_nT'][:, k]] == [f'{v:.3f}' for v in rows[column]]
    truth = json.loads((tmp_path / 'truth.json').read_text())
    for name in TRUTH_NAMES:
        assert sim['truth'][name] == truth['parameters'][name]['value'], name
    assert sim['truth']['quaternion'].tolist() == truth['initial_state']['quaternion']
    assert sim['truth']['omega_body_rad_s'].tolist() == truth['states']['omega_rad_s']
    assert sim['truth']['q_body_to_teme'].tolist() == truth['states']['quaternion']
    assert sim['t_s'].tolist() == truth['states']['t_s']
    assert sim['tle_lines'] == (tmp_path / 'satellite.tle').read_text().splitlines()
    unix_s = (sim['time'] - np.datetime64('1970-01-01T00:00:00', 'ns')) / np.timedelta64(1, 's')
    np.testing.assert_array_equal(sim['t_unix_s'], unix_s)


def test_dict_case_equals_its_file(tmp_path):
    toml = tmp_path / 'case.toml'
    lines = ['[satellite]', 'tle = """', SHORT_CASE['satellite']['tle'], '"""', '[session]',
             't1 = "2013-05-16T20:25:29Z"', 'span_min = 40.0', 'steps_s = [8.0]', 'seed = 7', '[truth]']
    lines += [f'{k} = {v}' for k, v in SHORT_CASE['truth'].items()]
    lines += ['[noise]', 'sigma_nT = 300.0', 'bias_nT = [1200.0, -800.0, 450.0]']
    toml.write_text('\n'.join(lines) + '\n')
    from_file, from_dict = magrec.simulate(str(toml)), magrec.simulate(SHORT_CASE)
    np.testing.assert_array_equal(from_file['h_device_nT'], from_dict['h_device_nT'])
    np.testing.assert_array_equal(from_file['time'], from_dict['time'])
    assert from_dict['h_device_nT'].shape == (301, 3)


def test_dict_case_errors_name_the_key():
    bad = {**SHORT_CASE, 'truth': {**SHORT_CASE['truth'], 'lambda_typo': 1.0}}
    with pytest.raises(magrec.InputError) as caught:
        magrec.simulate(bad)
    assert str(caught.value) == 'case: truth.lambda_typo: unknown key'
    bad = {**SHORT_CASE, 'truth': {**SHORT_CASE['truth'], 'mu': 1.5}}
    with pytest.raises(magrec.InputError, match=r'^case: truth.lambda: lambda = 1.226, mu = 1.5 are not physical'):
        magrec.simulate(bad)
    with pytest.raises(magrec.InputError, match='^case: session.span_min: expected a number, string, list or dict'):
        magrec.simulate({**SHORT_CASE, 'session': {**SHORT_CASE['session'], 'span_min': None}})


def test_simulate_then_blind_fit_recovers_the_truth():
    sim = magrec.simulate(SHORT_CASE)
    session = magrec.Session.from_arrays(sim['t_unix_s'], sim['h_device_nT'], sim['tle_lines'])
    result = magrec.fit(session)
    assert result.converged and result.diagnostics['verdict'] == 'good', result.diagnostics['reason']
    for name in TRUTH_NAMES:
        value, sigma, _ = result.parameters[name]
        assert abs(value - sim['truth'][name]) <= 3 * sigma, (name, value, sigma, sim['truth'][name])
    bias_sigma_nT = result.calibration['bias_sigma_nT']
    for k in range(3):
        assert abs(result.bias_nT[k] - sim['truth']['bias_nT'][k]) <= 3 * bias_sigma_nT[k], k
    # The attitude along the session against the simulated states (either quaternion sign): one
    # sample's noise alone is 300 nT / ~45 000 nT ~ 0.4 deg; the fit of 301 samples is far better.
    q_fit = np.column_stack([result.motion[f'q{i}'] for i in range(4)])
    q_true = sim['truth']['q_body_to_teme'][result.used]
    angle = 2 * np.arccos(np.clip(np.abs(np.sum(q_fit * q_true, axis=1)), 0, 1))
    assert np.degrees(angle.max()) < 1.0, np.degrees(angle.max())
