import numpy as np
import pytest
from baroinv.baroreflex.data.synthetic import (
    SyntheticConfig,
    beat_times,
    generate,
    heart_rate_from_beats,
    smootherstep,
)

SHORT = SyntheticConfig(duration_s=40.0, fs_hz=10.0)


def test_deterministic_per_seed_and_independent_of_n():
    a = list(generate(3, seed=7, config=SHORT))
    b = list(generate(5, seed=7, config=SHORT, batch=2))
    for x, y in zip(a, b[:3], strict=True):
        np.testing.assert_array_equal(x.H, y.H)
        np.testing.assert_array_equal(x.Psp, y.Psp)
    c = list(generate(1, seed=8, config=SHORT))
    assert not np.array_equal(a[0].Psp, c[0].Psp)


def test_ranges_are_physiological(params):
    recs = list(generate(40, seed=3, config=SyntheticConfig(duration_s=60.0, fs_hz=5.0)))
    lo, hi = params.reachable_band_bpm()
    for r in recs:
        assert 60.0 <= r.Psp.min() and r.Psp.max() <= 150.0
        assert lo < r.H.min() and r.H.max() < hi
        assert r.sampling_rate == pytest.approx(5.0)
        assert r.t[0] == 0.0 and r.duration == pytest.approx(60.0)


def test_smootherstep_is_c2_ramp():
    x = np.linspace(-0.5, 1.5, 2001)
    y = smootherstep(x)
    assert y[0] == 0 and y[-1] == 1 and np.all(np.diff(y) >= 0)
    h = x[1] - x[0]
    d2 = np.diff(y, 2) / h**2
    assert np.max(np.abs(np.diff(d2))) < 0.1  # no jump in the second derivative


def test_beats_of_constant_rate_give_that_rate():
    t = np.arange(0.0, 60.0, 0.2)
    H = np.full(t.size, 75.0)
    beats = beat_times(t, H)
    np.testing.assert_allclose(np.diff(beats), 0.8, rtol=1e-12)
    held = heart_rate_from_beats(t, beats)
    np.testing.assert_allclose(held, 75.0, rtol=1e-10)


def test_sample_and_hold_changes_only_at_beats():
    t = np.arange(0.0, 60.0, 0.2)
    H = 70.0 + 10.0 * np.sin(t / 5.0)
    beats = beat_times(t, H)
    held = heart_rate_from_beats(t, beats)
    changes = t[1:][np.diff(held) != 0]
    # every change happens on the first grid point at or after a beat ...
    first_after = t[np.searchsorted(t, beats[1:], side="left").clip(max=t.size - 1)]
    assert set(np.round(changes, 9)) <= set(np.round(first_after, 9))
    # ... and holds 60 / RR of the beat just completed
    for k, b in enumerate(beats[2:-1], start=2):
        i = np.searchsorted(t, b, side="right")
        assert held[i] == pytest.approx(60.0 / (beats[k] - beats[k - 1]), rel=1e-12)
    assert changes.size >= 0.9 * (beats.size - 2)


def test_corruptions_are_applied_as_configured():
    cfg = SyntheticConfig(duration_s=120.0, fs_hz=5.0, beats=True, ectopic_rate=0.02,
                          noise_bpm=0.0)
    rec = next(generate(1, seed=2, config=cfg))
    clean = next(generate(1, seed=2, config=SyntheticConfig(duration_s=120.0, fs_hz=5.0)))
    n_beats = 120 * clean.H.mean() / 60
    assert 0.005 * n_beats < rec.metadata["ectopic_beats"] < 0.05 * n_beats
    spikes = np.abs(rec.H - clean.H) > 12
    assert spikes.any()
    noisy = next(generate(1, seed=2, config=SyntheticConfig(duration_s=120.0, fs_hz=5.0,
                                                            noise_bpm=2.0)))
    assert np.std(noisy.H - clean.H) == pytest.approx(2.0, rel=0.1)


def test_config_rejects_rates_that_do_not_divide_the_grid():
    with pytest.raises(ValueError, match="divides"):
        SyntheticConfig(fs_hz=3.0)
