"""pytest set-up for the magrec module's tests: the module comes from PYTHONPATH (build/python, set
by CTest), the reference data from $MAGREC_TEST_DATA_DIR (tests/data), the CLI from $MAGREC_CLI."""
import os
import pathlib

import pytest

HERE = pathlib.Path(__file__).resolve().parent


@pytest.fixture(scope='session')
def data_dir():
    return pathlib.Path(os.environ.get('MAGREC_TEST_DATA_DIR', HERE.parents[1] / 'tests' / 'data'))


@pytest.fixture(scope='session')
def cli():
    path = os.environ.get('MAGREC_CLI')
    if not path:
        pytest.skip('MAGREC_CLI not set (run through ctest)')
    return path


@pytest.fixture(scope='session')
def example_dir():
    """The bundled simulated session (examples/aist-2013-05-16)."""
    return HERE.parents[1] / 'examples' / 'aist-2013-05-16'
