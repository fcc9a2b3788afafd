"""Recording-level context for the amortized network: what a window of the heart rate
cannot tell by itself.

Inside a +-13 s window, 1 bpm of white noise that the 2 s input smoothing lets through looks
like respiratory sinus arrhythmia, and a slow recording's residual wiggle like a fast one's
Mayer wave. Without knowing which kind of recording it is looking at, the network has to
pass some of the noise on every recording (on slow ones its error was mostly above 0.02 Hz,
twice the OCP's there). So, beside the parameters, the network is conditioned (FiLM) on
three numbers computed once from the whole recording:

    c_noise = log(sigma_hat / 1 bpm) / 2     sigma_hat: ``baroreflex.noise`` of the
                                             resampled, unsmoothed heart rate
    c_mayer = log(rms_0.04-0.15 Hz / 1 bpm) / 2    band RMS of the network's smoothed
    c_resp  = log(rms_0.15-0.50 Hz / 1 bpm) / 2    input H_in (linear trend removed)

each clipped to [-3, 3]. The band RMS is by Parseval from the FFT of the whole series. The
ratio of band power to noise power is the signal-to-noise ratio that decides how much a
filter should smooth; the network learns that rule across the training prior (0-3 bpm
noise, slow and fast set-point classes, beat-quantised heart rate).
"""

from __future__ import annotations

import numpy as np

from baroreflex.noise import estimate_noise_bpm

N_CONTEXT = 3
NAMES = ("noise", "mayer_band", "respiratory_band")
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
    """(c_noise, c_mayer, c_resp) of a recording: its unsmoothed and smoothed heart rate
    [bpm] on the network's uniform grid of step ``dt`` [s]."""
    values = [estimate_noise_bpm(H_measured_bpm, dt)]
    values += [band_rms(H_in_bpm, dt, b) for b in BANDS_HZ]
    c = np.log(np.maximum(values, FLOOR_BPM)) / 2.0
    return np.clip(c, -CLIP, CLIP)
