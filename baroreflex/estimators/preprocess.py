"""Preprocessing shared by every estimator: uniform grid, despiking, smoothing, derivatives.

    1. resample onto a uniform grid (linear interpolation) when the input is not uniform;
    2. despike with a Hampel filter: a sample further than ``hampel_sigmas`` robust standard
       deviations (1.4826 MAD), and at least ``hampel_min_bpm``, from the running median over
       ``hampel_window_s`` is replaced by that median. Real heart-rate series carry isolated
       ectopic / artefact spikes (15-30 bpm); the floor keeps clean or beat-quantised data,
       whose MAD is near 0, from being "despiked" at every transition;
    3. smooth and differentiate with a Savitzky-Golay filter (local polynomial of order
       ``savgol_order`` over ``savgol_window_s``), giving H, dH/dt and d2H/dt2.

Defaults were chosen by the sweep in ``comparisons/bench/preprocess.py`` (the measurements:
docs/measurements.md, "Algebraic inverse and preprocessing").
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from baroinv.baroreflex.data.recording import Recording
from baroinv.baroreflex.model.units import bpm_to_hz
from numpy.lib.stride_tricks import sliding_window_view
from scipy.signal import savgol_filter

UNIFORM_RTOL = 1e-3


@dataclass(frozen=True)
class PreprocessConfig:
    """Preprocessing settings; windows in seconds, converted to odd sample counts.

    The fixed Savitzky-Golay window (12 s, order 3) is within 3 % of the best P_sp NRMSE on
    white noise and on beat-quantised data; the estimators choose it per recording instead
    (:mod:`baroinv.baroreflex.estimators.adaptive`) unless told not to. The despike (4 s,
    3 robust sigmas, at least 5 bpm) removes ectopic spikes without touching clean data.
    """

    fs_hz: float | None = None  # resample to this rate; None keeps the median native rate
    despike: bool = True
    hampel_window_s: float = 4.0
    hampel_sigmas: float = 3.0
    hampel_min_bpm: float = 5.0
    savgol_window_s: float = 12.0
    savgol_order: int = 3

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class FilteredHeartRate:
    """Preprocessed heart rate on a uniform grid, in model units.

    t [s]; H_measured [bpm] (resampled, not despiked); H_despiked [bpm] (resampled and
    despiked, not smoothed); H [s^-1], dH [s^-2], d2H [s^-3] smoothed; ``despiked`` marks
    samples the Hampel filter replaced.
    """

    t: np.ndarray
    H_measured: np.ndarray
    H_despiked: np.ndarray
    H: np.ndarray
    dH: np.ndarray
    d2H: np.ndarray
    despiked: np.ndarray
    resampled: bool

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0])


def odd_window(seconds: float, dt: float, minimum: int) -> int:
    """Odd number of samples covering ``seconds`` at step ``dt`` (at least ``minimum``)."""
    n = max(minimum, int(round(seconds / dt)))
    return n if n % 2 else n + 1


def is_uniform(t: np.ndarray) -> bool:
    dt = np.diff(t)
    return bool(np.all(np.abs(dt - np.median(dt)) <= UNIFORM_RTOL * np.median(dt)))


def resample_uniform(rec: Recording, fs_hz: float | None = None) -> tuple[Recording, bool]:
    """``rec`` on a uniform grid at ``fs_hz`` (native median rate when None).

    Returns the recording and whether it was actually resampled.
    """
    fs = fs_hz or rec.sampling_rate
    if is_uniform(rec.t) and abs(fs - rec.sampling_rate) <= UNIFORM_RTOL * fs:
        return rec, False
    t = rec.t[0] + np.arange(0.0, rec.duration + 0.5 / fs, 1.0 / fs)
    t = t[t <= rec.t[-1] + 1e-9]

    def on_grid(x):
        return None if x is None else np.interp(t, rec.t, x)

    meta = {**rec.metadata, "resampled_from_hz": rec.sampling_rate, "resampled_to_hz": fs}
    out = Recording(t, on_grid(rec.H), on_grid(rec.P), on_grid(rec.Psp), rec.name, meta)
    return out, True


#: Window values held at once by :func:`hampel` (2**21 doubles = 16 MB per temporary): its
#: memory is O(N) whatever the window, not N x window.
HAMPEL_BLOCK_VALUES = 1 << 21


def hampel(
    x: np.ndarray, window: int, sigmas: float, min_deviation: float = 0.0
) -> tuple[np.ndarray, np.ndarray]:
    """Hampel filter with an odd ``window`` (samples). Returns (filtered, replaced mask).

    A sample is replaced when it is more than max(sigmas * 1.4826 MAD, min_deviation) from
    the window's median. The windows are taken in blocks of ``HAMPEL_BLOCK_VALUES`` values
    (exactly the same result as all at once).
    """
    half = window // 2
    padded = np.pad(x, half, mode="reflect")
    median = np.empty(x.size)
    mad = np.empty(x.size)
    rows = max(1, HAMPEL_BLOCK_VALUES // window)
    for a in range(0, x.size, rows):
        b = min(x.size, a + rows)
        windows = sliding_window_view(padded[a:b + 2 * half], window)
        median[a:b] = np.median(windows, axis=1)
        mad[a:b] = 1.4826 * np.median(np.abs(windows - median[a:b, None]), axis=1)
    threshold = np.maximum(sigmas * mad, min_deviation)
    replaced = np.abs(x - median) > np.maximum(threshold, 1e-9 * np.abs(median))
    return np.where(replaced, median, x), replaced


def filter_heart_rate(rec: Recording, cfg: PreprocessConfig | None = None) -> FilteredHeartRate:
    """Resample, despike, smooth and differentiate the heart rate of ``rec``."""
    cfg = cfg or PreprocessConfig()
    rec, resampled = resample_uniform(rec, cfg.fs_hz)
    dt = float(rec.t[1] - rec.t[0])
    H_bpm = rec.H
    despiked = np.zeros(H_bpm.size, dtype=bool)
    if cfg.despike:
        window = odd_window(cfg.hampel_window_s, dt, 3)
        if window < H_bpm.size:
            H_bpm, despiked = hampel(H_bpm, window, cfg.hampel_sigmas, cfg.hampel_min_bpm)
    window = odd_window(cfg.savgol_window_s, dt, cfg.savgol_order + 2)
    window = min(window, _largest_odd(H_bpm.size))
    order = min(cfg.savgol_order, window - 1)
    h = bpm_to_hz(H_bpm)
    H, dH, d2H = (
        savgol_filter(h, window, order, deriv=k, delta=dt, mode="interp") for k in (0, 1, 2)
    )
    return FilteredHeartRate(rec.t, rec.H, H_bpm, H, dH, d2H, despiked, resampled)


def _largest_odd(n: int) -> int:
    return n if n % 2 else n - 1
