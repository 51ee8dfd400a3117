"""Errors cross the Python boundary with the CLI's messages: magrec.InputError (a ValueError)
carries exactly what `magrec` prints after "magrec: error: "; SGP4 failures are
magrec.NumericalError (a RuntimeError)."""
import subprocess

import pytest

import magrec


def cli_error(cli, *args):
    run = subprocess.run([cli, *args], capture_output=True, text=True, timeout=30)
    assert run.returncode == 2, run.stderr
    line = run.stderr.strip().splitlines()[-1]
    assert line.startswith('magrec: error: ')
    return line[len('magrec: error: '):]


def test_exception_hierarchy():
    assert issubclass(magrec.InputError, ValueError)
    assert issubclass(magrec.NumericalError, RuntimeError)
    assert magrec.__version__.count('.') == 2


@pytest.mark.parametrize('name', ['tle-bad-checksum.tle', 'tle-line-missing.tle', 'tle-truncated-line.tle'])
def test_bad_tle_file_same_message_as_cli(data_dir, cli, name):
    path = str(data_dir / 'bad' / name)
    with pytest.raises(magrec.InputError) as caught:
        magrec.Tle.read(path)
    expected = cli_error(cli, 'propagate', '--tle', path, '--start', '2013-05-16T20:00:00Z',
                         '--stop', '2013-05-16T20:10:00Z', '--step', '60')
    assert str(caught.value) == expected


def test_bad_time_names_the_element(data_dir):
    tle = magrec.Tle.read(str(data_dir / 'orbit' / 'aist-2013-05-16-synthetic.tle'))[0]
    with pytest.raises(magrec.InputError, match=r'times\[1\]'):
        magrec.propagate(tle, ['2013-05-16T20:00:00Z', '2013-05-16T25:00:00Z'])
    with pytest.raises(magrec.InputError, match='dtype'):
        magrec.propagate(tle, [1.5, 2.5])


def test_decay_is_numerical_error():
    # A very low orbit with huge drag: SGP4 gives up within a day (python-sgp4: error 1, mean
    # eccentricity out of range, from 1000 min on).
    tle = magrec.Tle.from_lines('1 99999U 24001A   24001.00000000  .01000000  00000-0  10000-1 0  9992',
                                '2 99999  51.6000 100.0000 0010000  90.0000 270.0000 16.40000000    00')
    with pytest.raises(magrec.NumericalError):
        magrec.propagate_minutes(tle, [0.0, 20000.0])
