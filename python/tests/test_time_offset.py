"""magrec.fit(estimate_time_offset=True) through the Python module: the bundled example's first 20
minutes (time tags exact) from its truth. report_json() gets "time_offset" with the offset within 3
sigma of 0 s and a positive, finite sigma; without the option it is null."""
import json

import magrec


def test_time_offset_reaches_the_report(example_dir):
    session_dir = example_dir / 'session'
    session = magrec.Session.from_files(str(session_dir / 'measurements.csv'), str(session_dir / 'satellite.tle'),
                                        to='2013-05-16T20:45:29Z')
    truth = str(session_dir / 'truth.json')
    result = magrec.fit(session, initial=truth, calibration='none', estimate_time_offset=True)
    offset = json.loads(result.report_json())['time_offset']
    assert 0.0 < offset['sigma_s'] < 10.0
    assert abs(offset['value_s']) < 3.0 * offset['sigma_s']
    assert offset['convention'] == 'true time = time tag + value_s'
    plain = magrec.fit(session, initial=truth, calibration='none')
    assert json.loads(plain.report_json())['time_offset'] is None
