"""Session.from_files(gyro=...): the gyro check through the Python module. A gyro written here from
the example's truth.json (omega_D = A omega_B of the true device angles, A = Ry(alpha) Rz(beta)
Rx(gamma) written out in numpy, plus a known bias in deg/s) over the first 20 minutes; the fit
from the truth gives that bias back in report_json()'s "gyro_check", and a gyro file that does
not cover the window is a magrec.InputError naming it. With use_gyro=True the fit takes the gyro
(with simulated white noise) as data: report_json()'s "gyro_fusion" gives the noise and the bias
back."""
import json

import numpy as np
import pytest

import magrec


def rotation(axis, angle):
    c, s = np.cos(angle), np.sin(angle)
    return {'x': np.array([[1, 0, 0], [0, c, -s], [0, s, c]]),
            'y': np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
            'z': np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])}[axis]


def write_gyro(session_dir, path, bias_deg_s, noise_deg_s=0.0):
    """The truth's omega_D over the first 20 minutes plus a bias (and white noise) [deg/s]; returns
    the number of samples written."""
    truth = json.loads((session_dir / 'truth.json').read_text())
    p = truth['parameters']
    value = lambda name: p[name]['value'] if isinstance(p[name], dict) else p[name]
    a = rotation('y', value('alpha')) @ rotation('z', value('beta')) @ rotation('x', value('gamma'))
    t_s = np.array(truth['states']['t_s'])
    omega = np.array(truth['states']['omega_rad_s'])
    keep = t_s <= 1200.0
    w_deg_s = (omega[keep] @ a.T) * 180.0 / np.pi + bias_deg_s
    w_deg_s += noise_deg_s * np.random.default_rng(5).standard_normal(w_deg_s.shape)
    t1 = np.datetime64(truth['initial_state']['t1'].rstrip('Z'), 'ms')
    rows = ['time,gyro_x,gyro_y,gyro_z']
    for t, w in zip(t_s[keep], w_deg_s):
        rows.append('%sZ,%.9f,%.9f,%.9f' % (np.datetime_as_string(t1 + np.timedelta64(int(round(t * 1000)), 'ms')),
                                             *w))
    path.write_text('\n'.join(rows) + '\n')
    return int(keep.sum())


def test_gyro_check_reaches_the_report(example_dir, tmp_path):
    session_dir = example_dir / 'session'
    bias = np.array([0.25, -0.125, 0.0625])  # deg/s
    gyro = tmp_path / 'gyro.csv'
    samples = write_gyro(session_dir, gyro, bias)
    session = magrec.Session.from_files(str(session_dir / 'measurements.csv'), str(session_dir / 'satellite.tle'),
                                        to='2013-05-16T20:45:29Z', gyro=str(gyro), gyro_units='deg/s')
    result = magrec.fit(session, initial=str(session_dir / 'truth.json'))
    check = json.loads(result.report_json())['gyro_check']
    assert check['samples_used'] == samples
    assert check['frame'] == 'device'
    # The truth's own motion: what differs is the fit's error over 20 minutes of 817 nT noise (measured
    # 0.006, 0.003, 0.009 deg/s on the bias, RMS 0.010, 0.011, 0.006 deg/s).
    for i in range(3):
        assert check['bias_deg_s'][i] == pytest.approx(bias[i], abs=0.03), i
        assert check['rms_deg_s'][i] < 0.05, i

    late = tmp_path / 'late.csv'
    late.write_text('time,w1,w2,w3\n2013-05-17T00:00:00Z,0,0,0\n2013-05-17T00:00:01Z,0,0,0\n')
    with pytest.raises(magrec.InputError, match='late.csv: time: 0 of the gyro'):
        magrec.Session.from_files(str(session_dir / 'measurements.csv'), str(session_dir / 'satellite.tle'),
                                  gyro=str(late), gyro_units='rad/s')


def test_use_gyro_fits_its_rates_with_their_noise_and_bias(example_dir, tmp_path):
    session_dir = example_dir / 'session'
    bias, noise = np.array([0.2, -0.1, 0.05]), 0.02  # deg/s
    gyro = tmp_path / 'gyro.csv'
    samples = write_gyro(session_dir, gyro, bias, noise)
    session = magrec.Session.from_files(str(session_dir / 'measurements.csv'), str(session_dir / 'satellite.tle'),
                                        to='2013-05-16T20:45:29Z', gyro=str(gyro), gyro_units='deg/s')
    report = json.loads(magrec.fit(session, initial=str(session_dir / 'truth.json'), use_gyro=True).report_json())
    fusion = report['gyro_fusion']
    assert fusion['samples'] == samples
    assert fusion['sigma_deg_s'] == pytest.approx(noise, rel=0.15)
    assert fusion['sigma_source'].startswith('estimated')
    for i in range(3):
        assert abs(fusion['bias_deg_s'][i] - bias[i]) < 3 * fusion['bias_sigma_deg_s'][i], i
    assert report['gyro_check']['independent'] is False
    given = json.loads(magrec.fit(session, initial=str(session_dir / 'truth.json'), use_gyro=True,
                                  gyro_sigma_deg_s=noise).report_json())['gyro_fusion']
    assert given['sigma_source'] == 'given' and given['sigma_deg_s'] == pytest.approx(noise, rel=1e-12)
    with pytest.raises(magrec.InputError, match='--gyro-sigma: must be > 0'):
        magrec.fit(session, initial=str(session_dir / 'truth.json'), use_gyro=True, gyro_sigma_deg_s=-1.0)
    plain = magrec.Session.from_files(str(session_dir / 'measurements.csv'), str(session_dir / 'satellite.tle'),
                                      to='2013-05-16T20:45:29Z')
    with pytest.raises(magrec.InputError, match="--use-gyro: needs the gyro's rates"):
        magrec.fit(plain, initial=str(session_dir / 'truth.json'), use_gyro=True)
