"""The OCP's prior mean: the band split, when a mean is used, and that the NLP's regulariser
acts on P_sp - m."""

import numpy as np
import pytest
from baroinv.baroreflex.config import override
from baroinv.baroreflex.data.synthetic import scenario
from baroinv.inverse_ocp.prior import PriorMean, high_band, prior_mean
from baroinv.inverse_ocp.problem import (
    OCPConfig,
    OCPProblem,
    SolverOptions,
    TranscriptionConfig,
    Weighting,
)
from baroinv.inverse_ocp.solve import estimate
from baroinv.inverse_ocp.transcription import Transcription


def test_high_band_keeps_the_band_above_the_cutoff_and_removes_the_one_below():
    dt = 0.2
    t = np.arange(0.0, 600.0, dt)
    slow, fast = 3.0 * np.sin(2 * np.pi * 0.02 * t), np.sin(2 * np.pi * 0.3 * t + 0.4)
    out = high_band(80.0 + slow + fast, dt, 0.1)
    inner = slice(250, -250)  # 50 s from each end
    np.testing.assert_allclose(out[inner], fast[inner], atol=0.02)


def test_high_band_of_a_constant_is_zero():
    np.testing.assert_allclose(high_band(np.full(500, 95.0), 0.2, 0.1), 0.0, atol=1e-9)


@pytest.fixture(scope="module")
def white_and_held():
    white = next(iter(scenario("fast", duration_s=240.0).recordings(1, 3)))
    held = next(iter(scenario("beats", duration_s=240.0).recordings(1, 3)))
    return white, held


def _mean_of(rec, params, kind="auto", config=None):
    """(mean, record) of ``rec`` at 1 bpm with ``config`` (default: PriorMean(kind=kind))."""
    return prior_mean(rec.t, rec.H, rec.H, 1.0, params, config or PriorMean(kind=kind))


def test_auto_uses_the_filter_on_white_noise_only(white_and_held, params):
    white, held = white_and_held
    m, info = _mean_of(white, params)
    assert m is not None and m.shape == white.t.shape and info["kind"] == "wiener"
    assert info["noise_color"] < 0 < info["rms_mmHg"]
    m_held, info_held = _mean_of(held, params)
    assert m_held is None and info_held["kind"] == "none" and info_held["noise_color"] > 0
    assert "beats" in info_held["reason"]
    assert _mean_of(held, params, "wiener")[0] is not None  # forced
    assert _mean_of(white, params, "none")[0] is None


def test_the_mean_is_a_deterministic_function_of_the_data(white_and_held, params):
    white, _ = white_and_held
    a, b = _mean_of(white, params)[0], _mean_of(white, params)[0]
    assert np.array_equal(a, b)


def test_a_mean_follows_the_recordings_oscillations(white_and_held, params):
    """The filter's band above 0.1 Hz correlates with the true set-point's band."""
    white, _ = white_and_held
    m, _ = _mean_of(white, params)
    truth = high_band(white.Psp, float(white.t[1] - white.t[0]), 0.1)
    inner = slice(100, -100)
    assert np.corrcoef(m[inner], truth[inner])[0, 1] > 0.8


def test_the_fine_spectrum_brings_the_mean_closer_to_the_true_band(params):
    """Averaging the spectrum over 0.01 Hz (gated by 0.1 Hz) resolves the narrow-band
    oscillations that one 0.05 Hz average spreads over the noise between them (600 s: 0.312
    against 0.364 mmHg RMS here; closer on each of seeds 3-7)."""
    white = next(iter(scenario("fast").recordings(1, 4)))
    truth = high_band(white.Psp, float(white.t[1] - white.t[0]), 0.1)
    inner = slice(100, -100)

    def error(config):
        m, _ = _mean_of(white, params, config=config)
        return np.sqrt(np.mean((m - truth)[inner] ** 2))

    assert error(PriorMean()) < 0.95 * error(PriorMean(resolution_hz=None, smoothing_hz=0.05))


def test_the_regulariser_vanishes_where_P_sp_equals_the_mean(params):
    """R(P_sp - m) at a decision vector whose P_sp is m: only the slacks' starting floor."""
    N, dt, lam = 40, 0.2, 0.3
    nlp = Transcription(N, OCPProblem(), TranscriptionConfig(), SolverOptions(), params)
    t = np.arange(N) * dt
    Psp = 95.0 + 4.0 * np.sin(2 * np.pi * 0.3 * t)
    P, H = Psp + 2.0, np.full(N, 70.0)
    par_with = nlp.parameters(H, np.ones(N), 1.0, lam, dt, mean=Psp)
    x = nlp.initial_guess(H, P, Psp, dt, mean=Psp)
    J_reg = float(nlp.expressions(x, par_with)[7])
    floor = lam * 100.0 * 2e-6 * (N - 2)  # the slacks start at |step| + 1e-6 each
    assert J_reg == pytest.approx(floor, rel=1e-6)
    # without the mean the same P_sp pays its slope changes: lam * sum |d2 P_sp| / dt
    x0 = nlp.initial_guess(H, P, Psp, dt)
    J_plain = float(nlp.expressions(x0, nlp.parameters(H, np.ones(N), 1.0, lam, dt))[7])
    expected = lam * np.abs(np.diff(Psp, 2)).sum() / dt + floor
    assert J_plain == pytest.approx(expected, rel=1e-6)


def test_estimate_records_the_prior_and_scales_lambda(white_and_held, params):
    white, held = white_and_held
    cfg = override(OCPConfig(), level=0.0)
    on = estimate(white, params, cfg)
    off = estimate(white, params, override(cfg, kind="none"))
    assert on.ok and off.ok
    assert on.extra["prior_mean"]["kind"] == "wiener"
    assert off.extra["prior_mean"]["kind"] == "none"
    factor = OCPConfig().weighting.prior.lam_factor
    assert on.extra["lam"] == pytest.approx(factor * off.extra["lam"])
    doubled = estimate(white, params, override(cfg, lam_factor=2.0))
    assert doubled.extra["lam"] == pytest.approx(2.0 * off.extra["lam"])
    fixed = estimate(white, params, override(cfg, lam=0.2))
    assert fixed.extra["lam"] == 0.2  # a lambda the user gives is used as given
    assert estimate(held, params, cfg).extra["prior_mean"]["kind"] == "none"


def test_prior_settings_are_checked():
    with pytest.raises(ValueError, match="prior kind"):
        PriorMean(kind="gaussian")
    with pytest.raises(ValueError):
        Weighting(prior=PriorMean(cutoff_hz=0.0))
    with pytest.raises(ValueError, match="resolution_hz"):
        PriorMean(resolution_hz=0.2, smoothing_hz=0.1)
    with pytest.raises(ValueError, match="gate_sigmas"):
        PriorMean(gate_sigmas=-1.0)


@pytest.mark.parametrize("seed", [3, 5])
def test_the_length_dependent_gate_passes_the_oscillations_at_high_noise(params, seed):
    """At 2.5 bpm the set-point's bands are within 3 x the noise's power, and a gate at
    3 x withholds them; 1 + 5.5 / sqrt(k) (1.5 x over 600 s) lets them in (mmHg RMS to
    the true band above 0.1 Hz: 0.66 against 1.18 on seed 3, 0.45 against 0.96 on 5)."""
    rec = next(iter(scenario("fast", noise_bpm=2.5).recordings(1, seed)))
    truth = high_band(rec.Psp, float(rec.t[1] - rec.t[0]), 0.1)
    inner = slice(250, -250)

    def distance(config):
        m, info = prior_mean(rec.t, rec.H, rec.H, 2.5, params, config)
        assert info["gate_sigmas"] == config.gate_sigmas
        return float(np.sqrt(np.mean((m - truth)[inner] ** 2)))

    assert distance(PriorMean()) < 0.7 * distance(PriorMean(gate_sigmas=None))


def test_the_fine_average_spans_at_least_three_of_the_recordings_bins():
    prior = PriorMean()
    assert prior.resolution_for(600.0) == pytest.approx(0.01)
    assert prior.resolution_for(60.0) == pytest.approx(0.05)  # 3 / 60 s
    assert prior.resolution_for(20.0) == pytest.approx(0.1)  # never wider than the gate
    assert PriorMean(resolution_periods=0.0).resolution_for(60.0) == pytest.approx(0.01)
    assert PriorMean(resolution_hz=None).resolution_for(60.0) is None
    with pytest.raises(ValueError, match="resolution_periods"):
        PriorMean(resolution_periods=-1.0)


def test_the_record_names_the_resolution_used(white_and_held, params):
    white, _ = white_and_held
    _, info = _mean_of(white, params)
    assert info["resolution_hz"] == pytest.approx(3.0 / 240.0, rel=1e-2)


def test_a_fine_average_as_wide_as_the_gate_is_the_single_average(white_and_held, params):
    white, _ = white_and_held
    single, _ = _mean_of(white, params, config=PriorMean(resolution_hz=None))
    assert np.array_equal(_mean_of(white, params, config=PriorMean(resolution_hz=0.1))[0], single)
