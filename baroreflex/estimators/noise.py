"""The noise level of a heart-rate series, blind to physiology, seeing beat quantisation.

    sigma = 1.4826 MAD(r) / sqrt(1 - g_0),    r = H - SG_{w, 3}(H)

r is the residual to a local cubic (Savitzky-Golay) fit over a *short* window w (2 s, at
least 7 samples). A cubic over 2 s follows everything physiological - Mayer waves
(0.05-0.15 Hz) and respiratory sinus arrhythmia (0.15-0.4 Hz) pass its response almost
unchanged - so, unlike the residual to a long smooth, the bands do not count as noise. What
is left is the sample-to-sample noise; for white noise of variance sigma^2 the residual has
variance sigma^2 (1 - g_0) exactly (g_0 the filter's central weight, the operator I - G being
a projection), hence the correction. The MAD keeps isolated spikes (ectopic beats) out.
Unlike estimators built on differences, the residual to a fit also sees the quantisation
"noise" of heart rate formed from beat times: sample-and-hold leaves runs of identical
samples, whose differences are mostly 0 (a difference-based MAD reads ~0 there).

The same residual tells which kind of noise sigma measures (:func:`residual_lag1`): white
noise leaves a negative lag-1 correlation (about -0.27 at 5 Hz, the local cubic's
projection), heart rate held over each beat a positive one (about +0.2).
"""

from __future__ import annotations

import numpy as np
from baroinv.baroreflex.estimators.preprocess import odd_window
from scipy.signal import savgol_coeffs, savgol_filter

#: Smallest noise level reported [bpm]: noise-free data must not give a zero weight scale.
SIGMA_FLOOR_BPM = 0.1
WINDOW_S = 2.0
ORDER = 3


def residual_scale(window: int, order: int = ORDER) -> float:
    """sqrt(1 - g_0): the residual's standard deviation per unit white noise."""
    g = savgol_coeffs(window, order)
    return float(np.sqrt(1.0 - g[window // 2]))


def estimate_noise_bpm(H_bpm: np.ndarray, dt: float, window_s: float = WINDOW_S,
                       order: int = ORDER) -> float:
    """Robust noise level [bpm] of heart rate ``H_bpm`` sampled every ``dt`` [s]."""
    H = np.asarray(H_bpm, float)
    window = odd_window(window_s, dt, order + 4)
    if H.size < window + 2:
        window = max(order + 2 + (order % 2 == 0), (H.size - 2) // 2 * 2 - 1)
        if window <= order + 1:
            return SIGMA_FLOOR_BPM
    half = window // 2
    r = (H - savgol_filter(H, window, order))[half:H.size - half]
    mad = float(np.median(np.abs(r - np.median(r))))
    return max(SIGMA_FLOOR_BPM, 1.4826 * mad / residual_scale(window, order))


def residual_lag1(H_bpm: np.ndarray, dt: float, window_s: float = WINDOW_S) -> float:
    """Lag-1 autocorrelation of the noise estimator's residual H - SG(H): the noise's colour,
    negative for white noise, positive for beat-held heart rate (0 when there is too little
    data or no residual)."""
    H = np.asarray(H_bpm, float)
    window = odd_window(window_s, dt, 7)
    if H.size < 3 * window:
        return 0.0
    r = (H - savgol_filter(H, window, ORDER))[window:-window]
    r = r - r.mean()
    denom = float(np.dot(r, r))
    return float(np.dot(r[:-1], r[1:]) / denom) if denom > 0 else 0.0


def held_over_beats(colour: float) -> bool:
    """Whether a :func:`residual_lag1` value says the heart rate's error is held over beats
    (positive) rather than white (negative): the one threshold every colour-driven choice
    uses."""
    return colour > 0
