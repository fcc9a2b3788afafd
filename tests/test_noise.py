import numpy as np
import pytest
from baroinv.baroreflex.data.synthetic import SCENARIOS, scenario
from baroinv.baroreflex.estimators.noise import SIGMA_FLOOR_BPM, estimate_noise_bpm
from scipy.signal import savgol_filter


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_recovers_the_known_noise_level_on_every_scenario(name):
    for rec in scenario(name, duration_s=300.0).recordings(2, seed=17):
        est = estimate_noise_bpm(rec.H, 0.2)
        assert est == pytest.approx(rec.metadata["noise_realised_bpm"], rel=0.15)
        if not rec.metadata["beats"]:  # white noise only: the nominal level too
            assert est == pytest.approx(rec.metadata["noise_bpm"], rel=0.15)


def test_physiological_bands_are_not_noise():
    clean = next(scenario("fast", duration_s=300.0, noise_bpm=0.0).recordings(1, seed=4))
    assert estimate_noise_bpm(clean.H, 0.2) < 0.15
    # the residual to a 12 s smooth (the former estimate) reads the same physiology as noise
    r = clean.H - savgol_filter(clean.H, 61, 3)
    assert 1.4826 * np.median(np.abs(r - np.median(r))) > 0.3


def test_white_noise_at_other_rates_and_the_floor():
    rng = np.random.default_rng(0)
    for fs in (2.0, 10.0, 25.0):
        t = np.arange(0, 600, 1 / fs)
        H = 90 + 5 * np.sin(2 * np.pi * 0.1 * t) + 2 * np.sin(2 * np.pi * 0.3 * t)
        assert estimate_noise_bpm(H + rng.normal(0, 2.0, t.size), 1 / fs) == \
            pytest.approx(2.0, rel=0.1)
    assert estimate_noise_bpm(np.full(100, 70.0), 0.2) == SIGMA_FLOOR_BPM
    assert estimate_noise_bpm(np.full(5, 70.0), 0.2) == SIGMA_FLOOR_BPM
