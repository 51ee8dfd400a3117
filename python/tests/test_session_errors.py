"""Every malformed input of tests/data/bad/cases.tsv that `magrec fit` or `magrec simulate` refuses
(exit 2) is refused by Session.from_files + fit (or magrec.simulate) with magrec.InputError whose
text is exactly what the CLI prints after "magrec: error: " (bytes of a binary input that it quotes,
not UTF-8, as \\xNN); checks of from_arrays name the array element."""
import pathlib
import subprocess
import warnings

import numpy as np
import pytest

import magrec

BAD = pathlib.Path(__file__).resolve().parents[2] / 'tests' / 'data' / 'bad'


def corpus_cases(exit_code, commands):
    cases = []
    for number, line in enumerate((BAD / 'cases.tsv').read_text().splitlines(), 1):
        if line.startswith('#') or line.startswith('file\t'):
            continue
        name, command, code = line.split('\t')[:3]
        if code == exit_code and command.split()[0] in commands:
            cases.append(pytest.param(name, command, id=f'{name}:{number}'))
    return cases


def refused_cases():
    return corpus_cases('2', ('fit', 'simulate'))


def substitute(command, name, out):
    return [word.replace('{file}', str(BAD / name)).replace('{good_tle}', str(BAD / 'good' / 'satellite.tle'))
            .replace('{good_csv}', str(BAD / 'good' / 'short.csv')).replace('{truth}', str(BAD / 'good' / 'truth.json'))
            .replace('{good_case}', str(BAD / 'good' / 'case.toml')).replace('{out}', str(out))
            .replace('{bad}', str(BAD))
            for word in command.split()]


# `magrec fit` options -> (keyword, conversion) of Session.from_files or fit(); None: a flag.
SESSION_OPTIONS = {'--measurements': ('measurements', str), '--tle': ('tle', str), '--from': ('from_', str),
                   '--to': ('to', str), '--config': ('config', str), '--columns': ('columns', str),
                   '--units': ('units', str), '--time-format': ('time_format', str), '--norad': ('norad', int),
                   '--name': ('name', str), '--skip-bad-rows': ('skip_bad_rows', None)}
FIT_OPTIONS = {'--initial': ('initial', str), '--max-iterations': ('max_iterations', int), '--fix': ('fix', str),
               '--robust': ('robust', str), '--robust-scale': ('robust_scale_nT', float),
               '--calibration': ('calibration', str), '--seed': ('seed', int), '--threads': ('threads', int),
               '--search-rounds': ('search_rounds', int), '--search-budget': ('search_budget_s', float),
               '--bias-drift': ('bias_drift', None), '--keep-outliers': ('keep_outliers', None),
               '--inertia-kg-m2': ('inertia_kg_m2', str), '--torque-rate': ('torque_rate', None)}
WRITE_OPTIONS = {'--out': ('out_dir', str), '--aem': ('aem', str), '--step': ('step_s', float),
                 '--frame': ('frame', str), '--no-plot': (None, None)}  # Reconstruction.write


def python_call(args):
    """magrec.simulate, or Session.from_files + fit + write, with the keywords of a `magrec` command line."""
    if args[0] == 'simulate':
        magrec.simulate(args[args.index('--config') + 1])
        return
    session_kwargs, fit_kwargs, write_kwargs = {}, {}, {}
    words = iter(args[1:])
    for name in words:
        for options, kwargs in ((SESSION_OPTIONS, session_kwargs), (FIT_OPTIONS, fit_kwargs),
                                (WRITE_OPTIONS, write_kwargs)):
            if name in options:
                keyword, convert = options[name]
                value = True if convert is None else convert(next(words))
                if keyword is not None:
                    kwargs[keyword] = value
                break
        else:
            raise AssertionError(f'no Python keyword for {name}')
    result = magrec.fit(magrec.Session.from_files(**session_kwargs), **fit_kwargs)
    result.write(write_kwargs.pop('out_dir'), **write_kwargs)
    return result


@pytest.mark.parametrize('name,command', refused_cases())
def test_same_message_as_cli(cli, tmp_path, name, command):
    args = substitute(command, name, tmp_path / 'out')
    # Bytes of a binary input quoted in a message are \xNN in Python (str(e) is always printable).
    run = subprocess.run([cli, '--quiet', *args], capture_output=True, timeout=60)
    stderr = run.stderr.decode('utf-8', 'backslashreplace')
    assert run.returncode == 2, stderr
    prefix = 'magrec: error: '
    assert prefix in stderr, stderr
    expected = stderr[stderr.rindex(prefix) + len(prefix):].rstrip('\n')
    with pytest.raises(magrec.InputError) as caught:
        python_call(args)
    assert str(caught.value) == expected


@pytest.mark.parametrize('name,command', corpus_cases('0', ('fit',)))
def test_accepted_inputs_give_the_cli_report(cli, tmp_path, name, command):
    # The dialects, duplicates and options the CLI accepts (with --max-iterations 0 from the truth):
    # the same report.json, warnings included.
    run = subprocess.run([cli, '--quiet', *substitute(command, name, tmp_path / 'cli')], capture_output=True,
                         timeout=60)
    assert run.returncode == 0, run.stderr
    with warnings.catch_warnings():
        warnings.simplefilter('ignore')
        result = python_call(substitute(command, name, tmp_path / 'python'))
    assert result.report_json() == (tmp_path / 'cli' / 'report.json').read_text()
    assert (tmp_path / 'python' / 'motion.csv').read_text() == (tmp_path / 'cli' / 'motion.csv').read_text()


def test_from_arrays_checks_name_the_element():
    tle = (BAD / 'good' / 'satellite.tle').read_text()
    t = np.datetime64('2013-05-16T20:25:29', 'ns') + np.arange(100) * np.timedelta64(5, 's')
    h = np.tile([20000.0, -5000.0, 30000.0], (100, 1))
    with pytest.raises(magrec.InputError, match=r'^h_device_nT: expected an array of shape \(N, 3\)'):
        magrec.Session.from_arrays(t, h[:, :2], tle)
    with pytest.raises(magrec.InputError, match=r'^times: 99 values for 100 rows of h_device_nT'):
        magrec.Session.from_arrays(t[:-1], h, tle)
    bad = h.copy()
    bad[7, 1] = np.nan
    with pytest.raises(magrec.InputError, match=r'^h_device_nT\[7, 1\]: not a finite number'):
        magrec.Session.from_arrays(t, bad, tle)
    swapped = t.copy()
    swapped[[3, 4]] = swapped[[4, 3]]
    with pytest.raises(magrec.InputError, match=r'^times\[4\]: .*times must increase'):
        magrec.Session.from_arrays(swapped, h, tle)
    with pytest.raises(magrec.InputError, match=r'^times\[2\]: '):
        magrec.Session.from_arrays(['2013-05-16T20:25:29Z', '2013-05-16T20:25:34Z', 'yesterday'], h[:3], tle)


def test_warnings_are_python_warnings(data_dir):
    # An extra column is ignored with a warning: a UserWarning in Python (an error under -W error).
    good = data_dir / 'bad' / 'good'
    kwargs = {'measurements': BAD / 'csv-extra-column.csv', 'tle': good / 'satellite.tle'}
    with pytest.warns(UserWarning, match='temperature_C'):
        session = magrec.Session.from_files(**kwargs)
    assert any('temperature_C' in w for w in session.warnings)
    with warnings.catch_warnings():
        warnings.simplefilter('error')
        with pytest.raises(UserWarning, match='temperature_C'):
            magrec.Session.from_files(**kwargs)
