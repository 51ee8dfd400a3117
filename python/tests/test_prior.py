"""magrec.fit(prior=...): Gaussian priors through the Python module, on the bundled example's first
20 minutes from its truth. A prior on lambda as tight as the data's own sigma halves the variance
(sigma_post = sigma_data / sqrt(2), prior_share 0.5); the dict and string forms are the same prior;
a bad prior is a magrec.InputError naming --prior as the CLI does."""
import math

import pytest

import magrec


def test_prior_combines_with_the_data(example_dir):
    session_dir = example_dir / 'session'
    session = magrec.Session.from_files(str(session_dir / 'measurements.csv'), str(session_dir / 'satellite.tle'),
                                        to='2013-05-16T20:45:29Z')
    truth = str(session_dir / 'truth.json')
    plain = magrec.fit(session, initial=truth, calibration='none')
    assert plain.priors is None
    sigma_data = plain.parameters['lambda'].sigma
    text = magrec.fit(session, initial=truth, calibration='none', prior='lambda=1.226:%.17g' % sigma_data)
    as_dict = magrec.fit(session, initial=truth, calibration='none', prior={'lambda': (1.226, sigma_data)})
    term = text.priors['parameters']['lambda']
    assert term['sigma_data_only'] == pytest.approx(sigma_data, rel=0.01)
    assert term['sigma'] == pytest.approx(sigma_data / math.sqrt(2.0), rel=0.03)
    assert term['prior_share'] == pytest.approx(0.5, abs=0.02)
    assert as_dict.priors['parameters']['lambda']['sigma'] == term['sigma']
    assert text.parameters['lambda'].sigma == term['sigma']

    with pytest.raises(magrec.InputError, match='--prior'):
        magrec.fit(session, initial=truth, prior='lambda=1.2:-1')
