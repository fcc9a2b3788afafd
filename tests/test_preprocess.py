import numpy as np
import pytest
from baroinv.baroreflex.data.recording import Recording
from baroinv.baroreflex.estimators.preprocess import (
    PreprocessConfig,
    filter_heart_rate,
    hampel,
    odd_window,
    resample_uniform,
)


def test_hampel_replaces_isolated_spikes_only():
    rng = np.random.default_rng(0)
    x = 70 + rng.normal(0, 0.5, 500)
    spikes = [50, 51, 200, 401]
    x_spiky = x.copy()
    x_spiky[spikes] += 25.0
    y, replaced = hampel(x_spiky, 21, 3.0)
    assert set(spikes) <= set(np.flatnonzero(replaced))
    assert replaced.sum() < 15
    assert np.max(np.abs(y[spikes] - 70)) < 2.0


def test_hampel_leaves_flat_beat_quantised_steps_alone():
    x = np.repeat([70.0, 72.0, 71.0, 73.0], 25)
    y, replaced = hampel(x, 9, 3.0, min_deviation=5.0)
    np.testing.assert_array_equal(y, x)
    assert not replaced.any()


def test_savgol_derivatives_of_a_cubic_are_exact():
    t = np.arange(0.0, 60.0, 0.2)
    H_bpm = 80 + 0.5 * t - 0.01 * t**2 + 1e-4 * t**3
    rec = Recording(t, H_bpm)
    f = filter_heart_rate(rec, PreprocessConfig(despike=False, savgol_window_s=8.0))
    np.testing.assert_allclose(f.H * 60, H_bpm, atol=1e-9)
    np.testing.assert_allclose(f.dH * 60, 0.5 - 0.02 * t + 3e-4 * t**2, atol=1e-9)
    np.testing.assert_allclose(f.d2H * 60, -0.02 + 6e-4 * t, atol=1e-8)


def test_resample_uniform_grid():
    t = np.cumsum(np.r_[0.0, np.random.default_rng(1).uniform(0.6, 1.0, 99)])
    rec = Recording(t, 70 + np.sin(t))
    out, changed = resample_uniform(rec, 5.0)
    assert changed and np.allclose(np.diff(out.t), 0.2)
    assert out.t[0] == t[0] and out.t[-1] <= t[-1]
    same, changed = resample_uniform(out, 5.0)
    assert not changed and same is out


def test_odd_window():
    assert odd_window(12.0, 0.2, 5) == 61
    assert odd_window(0.1, 0.2, 5) == 5
    assert odd_window(1.0, 0.5, 3) == 3


@pytest.mark.parametrize("n", [11, 12, 40])
def test_short_recordings_still_filter(n):
    t = np.arange(n) * 0.2
    f = filter_heart_rate(Recording(t, np.full(n, 75.0)))
    np.testing.assert_allclose(f.H * 60, 75.0)


def _hampel_all_windows_at_once(x, window, sigmas, min_deviation):
    """The filter's definition, N x window memory: the reference for the blocked version."""
    from numpy.lib.stride_tricks import sliding_window_view

    padded = np.pad(x, window // 2, mode="reflect")
    windows = sliding_window_view(padded, window)
    median = np.median(windows, axis=1)
    mad = 1.4826 * np.median(np.abs(windows - median[:, None]), axis=1)
    threshold = np.maximum(sigmas * mad, min_deviation)
    replaced = np.abs(x - median) > np.maximum(threshold, 1e-9 * np.abs(median))
    return np.where(replaced, median, x), replaced


@pytest.mark.parametrize("block", [7, 100, 1 << 21])
def test_hampel_in_blocks_equals_all_windows_at_once(monkeypatch, block):
    import baroinv.baroreflex.estimators.preprocess as pre

    rng = np.random.default_rng(0)
    x = 75 + rng.normal(0, 1, 1001) + 20 * (rng.random(1001) < 0.03)
    monkeypatch.setattr(pre, "HAMPEL_BLOCK_VALUES", block)
    for window in (3, 21, 201):
        got, got_mask = pre.hampel(x, window, 3.0, 5.0)
        ref, ref_mask = _hampel_all_windows_at_once(x, window, 3.0, 5.0)
        assert np.array_equal(got, ref) and np.array_equal(got_mask, ref_mask)


def test_hampel_memory_is_linear_in_n_not_n_times_window():
    import tracemalloc

    from baroinv.baroreflex.estimators.preprocess import HAMPEL_BLOCK_VALUES, hampel

    n, window = 20_000, 2001  # 20 s at 1 kHz, 2 s window: N x window is 320 MB of doubles
    x = 75 + np.random.default_rng(1).normal(0, 1, n)
    tracemalloc.start()
    hampel(x, window, 3.0, 5.0)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 30 * n * 8 + 4 * HAMPEL_BLOCK_VALUES * 8  # a few copies of x + 2 blocks
