"""Every malformed input of tests/data/bad/cases.tsv that `magrec fit` or `magrec simulate` refuses
(exit 2) is refused by Session.from_files + fit (or magrec.simulate) with magrec.InputError whose
text is exactly what the CLI prints after "magrec: error: "; checks of from_arrays name the array
element."""
import pathlib
import subprocess

import numpy as np
import pytest

import magrec

BAD = pathlib.Path(__file__).resolve().parents[2] / 'tests' / 'data' / 'bad'


def refused_cases():
    cases = []
    for line in (BAD / 'cases.tsv').read_text().splitlines():
        if line.startswith('#') or line.startswith('file\t'):
            continue
        name, command, code = line.split('\t')[:3]
        if code == '2' and command.split()[0] in ('fit', 'simulate'):
            cases.append(pytest.param(name, command, id=name))
    return cases


def substitute(command, name, out):
    return [word.replace('{file}', str(BAD / name)).replace('{good_tle}', str(BAD / 'good' / 'satellite.tle'))
            .replace('{good_csv}', str(BAD / 'good' / 'short.csv')).replace('{truth}', str(BAD / 'good' / 'truth.json'))
            .replace('{good_case}', str(BAD / 'good' / 'case.toml')).replace('{out}', str(out))
            for word in command.split()]


def option(args, name):
    return args[args.index(name) + 1]


@pytest.mark.parametrize('name,command', refused_cases())
def test_same_message_as_cli(cli, tmp_path, name, command):
    args = substitute(command, name, tmp_path / 'out')
    run = subprocess.run([cli, '--quiet', *args], capture_output=True, text=True, timeout=60)
    assert run.returncode == 2, run.stderr
    expected = run.stderr.strip().splitlines()[-1]
    assert expected.startswith('magrec: error: ')
    with pytest.raises(magrec.InputError) as caught:
        if args[0] == 'simulate':
            magrec.simulate(option(args, '--config'))
        else:
            config = option(args, '--config') if '--config' in args else None
            session = magrec.Session.from_files(measurements=option(args, '--measurements'), tle=option(args, '--tle'),
                                                config=config)
            magrec.fit(session, initial=option(args, '--initial'), max_iterations=int(option(args, '--max-iterations')))
    assert str(caught.value) == expected[len('magrec: error: '):]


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
