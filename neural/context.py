"""Recording-level context for the amortized network: what a window of the heart rate
cannot tell by itself.

Inside a +-13 s window, 1 bpm of white noise that the 2 s input smoothing lets through looks
like respiratory sinus arrhythmia, and a slow recording's residual wiggle like a fast one's
Mayer wave. Without knowing which kind of recording it is looking at, the network has to
pass some of the noise on every recording. So, beside the parameters, the network is
conditioned (FiLM) on four numbers computed once from the whole recording:

    c_noise = log(sigma_hat / 1 bpm) / 2     sigma_hat: the noise level
                                             (``baroinv.baroreflex.estimators.noise``) of the
                                             resampled, unsmoothed heart rate
    c_mayer = log(rms_0.04-0.15 Hz / 1 bpm) / 2    band RMS of the network's smoothed
    c_resp  = log(rms_0.15-0.50 Hz / 1 bpm) / 2    input H_in (linear trend removed)
    c_color = lag-1 autocorrelation of the residual that sigma_hat is measured on

each clipped to [-3, 3]. c_color tells what kind of noise sigma_hat is: white noise leaves a
residual with a negative lag-1 correlation (about -0.27 at 5 Hz: the local cubic's
projection), heart rate held over each beat a positive one (about +0.2). The two call for
different smoothing at the same sigma_hat. What each number bought is measured in
docs/measurements.md ("Amortized PIISNE").

The band RMS is by Parseval from the FFT of the whole series. The
ratio of band power to noise power is the signal-to-noise ratio that decides how much a
filter should smooth; the network learns that rule across the training prior (0-3 bpm
noise, slow and fast set-point classes, beat-quantised heart rate).
"""

from __future__ import annotations

import numpy as np
from baroinv.baroreflex.estimators.noise import estimate_noise_bpm, residual_lag1

N_CONTEXT = 4
NAMES = ("noise", "mayer_band", "respiratory_band", "noise_color")
#: the unit each value is reported in ("" for the dimensionless colour)
UNITS = {"noise": "bpm", "mayer_band": "bpm", "respiratory_band": "bpm", "noise_color": ""}
BANDS_HZ = ((0.04, 0.15), (0.15, 0.50))
FLOOR_BPM = 0.01
CLIP = 3.0


def band_rms(x: np.ndarray, dt: float, band: tuple[float, float]) -> float:
    """RMS [units of x] of the part of ``x`` (linear trend removed) in ``band`` [Hz]."""
    x = np.asarray(x, float)
    n = x.size
    k = np.arange(n)
    x = x - np.polyval(np.polyfit(k, x, 1), k)
    X = np.fft.rfft(x)
    f = np.fft.rfftfreq(n, dt)
    inside = (f >= band[0]) & (f < band[1])
    return float(np.sqrt(2.0 * np.sum(np.abs(X[inside]) ** 2)) / n)


def context_features(H_measured_bpm: np.ndarray, H_in_bpm: np.ndarray, dt: float) -> np.ndarray:
    """(c_noise, c_mayer, c_resp, c_color) of a recording: its unsmoothed and smoothed heart
    rate [bpm] on the network's uniform grid of step ``dt`` [s]."""
    values = [estimate_noise_bpm(H_measured_bpm, dt)]
    values += [band_rms(H_in_bpm, dt, b) for b in BANDS_HZ]
    c = np.log(np.maximum(values, FLOOR_BPM)) / 2.0
    c = np.append(c, residual_lag1(H_measured_bpm, dt))
    return np.clip(c, -CLIP, CLIP)


def in_units(name: str, c: float) -> float:
    """A context value back in its units: bpm for the noise level and band RMS, the
    correlation itself for the noise colour."""
    return float(np.exp(2.0 * c)) if UNITS[name] else float(c)


def context_report(context) -> dict:
    """{name: value in its units} for an estimate's JSON (``<name>_bpm`` for levels)."""
    return {(f"{n}_{UNITS[n]}" if UNITS[n] else n): in_units(n, c)
            for n, c in zip(NAMES, context, strict=False)}
