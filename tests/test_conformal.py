"""Split-conformal bands (baroinv.baroreflex.estimators.conformal) and the algebraic inverse's
band."""

from types import SimpleNamespace

import numpy as np
import pytest
from baroinv.baroreflex.data.synthetic import scenario
from baroinv.baroreflex.estimators.algebraic import AlgebraicConfig, estimate
from baroinv.baroreflex.estimators.conformal import (
    LEVELS,
    SLOPE_FLOOR,
    ConformalBand,
    calibrate_table,
    local_slope_rms,
)
from scipy.stats import norm


def test_local_slope_rms_of_a_line_and_a_sine():
    t = np.arange(0.0, 200.0, 0.2)
    np.testing.assert_allclose(local_slope_rms(t, 3.0 * t), 3.0, rtol=1e-9)
    # RMS of the slope of A sin(w t) is A w / sqrt(2) over whole periods (10 s = 1 period)
    w = 2 * np.pi / 10.0
    g = local_slope_rms(t, 2.0 * np.sin(w * t), window_s=10.0)
    np.testing.assert_allclose(g[100:-100], 2.0 * w / np.sqrt(2), rtol=0.02)


def test_calibration_recovers_a_known_scale():
    """Errors drawn as u * N(0, 1) with u = exp(b0) sigma^b1 (g + G0)^b2: the fit returns
    (b0, b1, b2) and the scores' quantiles are those of |N(0, 1)|."""
    rng = np.random.default_rng(3)
    b = (-1.0, 0.8, 0.5)
    t = np.arange(0.0, 600.0, 0.2)
    samples = {}
    for name, amp in (("calm", 0.5), ("busy", 4.0)):
        runs = []
        for sigma in (0.5, 1.0, 3.0):
            x = 100 + amp * np.sin(2 * np.pi * t / 30.0) * (1 + t / 600)
            est = SimpleNamespace(t=t, P=x, Psp=x)
            u = np.exp(b[0]) * sigma ** b[1] * (local_slope_rms(t, x) + SLOPE_FLOOR) ** b[2]
            errors = {k: np.abs(u * rng.normal(size=t.size)) for k in ("P", "Psp")}
            runs.append((est, np.ones(t.size, bool), sigma, errors))
        samples[name] = runs
    table = calibrate_table(samples)
    # log|N(0,1)| has mean -0.635: the intercept absorbs it
    np.testing.assert_allclose(table.coef["Psp"], (b[0] - 0.635, b[1], b[2]), atol=0.03)
    expected = norm.ppf(0.5 + np.array(LEVELS) / 2) / np.exp(-0.635)
    np.testing.assert_allclose(table.quantiles["Psp"], expected, rtol=0.04)


@pytest.fixture(scope="module")
def fast_recordings():
    return list(scenario("fast", duration_s=300).recordings(2, seed=930))


def test_algebraic_band_orders_and_covers(fast_recordings):
    cover = []
    for rec in fast_recordings:
        est = estimate(rec)
        b = est.bands
        assert np.all(b["Psp_lo"] < est.Psp) and np.all(est.Psp < b["Psp_hi"])
        assert np.all(b["P_lo"] < est.P) and np.all(est.P < b["P_hi"])
        assert est.extra["band"]["level"] == 0.9
        cover.append(est.extra["band"]["Psp_coverage"])
    assert 0.8 <= np.mean(cover) <= 0.99, cover
    narrow = estimate(fast_recordings[-1], config=AlgebraicConfig(band=ConformalBand(0.5)))
    w50 = narrow.bands["Psp_hi"] - narrow.bands["Psp_lo"]
    w90 = est.bands["Psp_hi"] - est.bands["Psp_lo"]
    assert np.all(w50 < w90)
    off = estimate(fast_recordings[0], config=AlgebraicConfig(band=ConformalBand(0.0)))
    assert off.bands == {} and "band" not in off.extra


def test_calibration_with_the_recording_factor_recovers_its_exponent():
    rng = np.random.default_rng(5)
    b = (-1.2, 0.9, 0.4, 0.3)
    t = np.arange(0.0, 600.0, 0.2)
    samples = {}
    for name, amp in (("calm", 0.5), ("busy", 4.0)):
        runs = []
        for sigma, window in ((0.5, 20.0), (1.0, 5.0), (3.0, 32.0), (1.0, 12.7)):
            x = 100 + amp * np.sin(2 * np.pi * t / 30.0) * (1 + t / 600)
            est = SimpleNamespace(t=t, P=x, Psp=x,
                                  extra={"smoothing": {"savgol_window_s": window}})
            u = (np.exp(b[0]) * sigma ** b[1] * (local_slope_rms(t, x) + SLOPE_FLOOR) ** b[2]
                 * window ** b[3])
            errors = {k: np.abs(u * rng.normal(size=t.size)) for k in ("P", "Psp")}
            runs.append((est, np.ones(t.size, bool), sigma, errors))
        samples[name] = runs
    table = calibrate_table(samples, with_factor=True)
    np.testing.assert_allclose(table.coef["P"], (b[0] - 0.635, *b[1:]), atol=0.03)


def test_the_fourth_factor_is_the_window_or_the_noise_colour():
    from baroinv.baroreflex.estimators.conformal import recording_factor

    assert recording_factor(SimpleNamespace(extra={"smoothing": {"savgol_window_s": 8.0}})) == 8.0
    colour = SimpleNamespace(extra={"context": {"noise_color": 0.2}})
    assert recording_factor(colour) == pytest.approx(np.exp(0.2))
    assert recording_factor(SimpleNamespace(extra={})) is None
