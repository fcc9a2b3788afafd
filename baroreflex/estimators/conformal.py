"""Split-conformal credible bands for point estimators, with a locally adaptive scale.

For estimators without a posterior (the amortized network, the algebraic inverse), a band is
calibrated on simulated recordings whose truth is known. The score of a sample is
|error| / u, with the scale [mmHg]

    u = exp(b0) * sigma_hat^b1 * (g + G0)^b2  [* w^b3],

sigma_hat [bpm] the recording's noise level
(:func:`baroinv.baroreflex.estimators.noise.estimate_noise_bpm`) and g [mmHg/s] the local
RMS, over ``SLOPE_WINDOW_S``, of the slope of the estimate itself (P_sp for the P_sp band,
P for the P band). Errors grow with the noise and with how fast the
estimate moves; a scale by sigma_hat alone over-covers where beat quantisation inflates
sigma_hat and under-covers where the set-point moves fast. For an estimator that smooths the
heart rate over a window chosen per recording (the algebraic inverse), a fourth coefficient
b3 lets the scale follow that choice through w = the window [s] (for the amortized network
w = exp of the noise's colour, :func:`recording_factor`): a short window lets noise into the
estimate's slope, which the slope term would otherwise read as fast physiology. The
half-width at level L is q(L) u, q the pooled quantile of the calibration scores.

:func:`calibrate_table` fits (b0, b1, b2) by least squares of log |error| on
(1, log sigma_hat, log(g + G0)) and then the score quantiles, every scenario weighted
equally; a method keeps its fitted :class:`ConformalTable` as constants
(``comparisons/bench/conformal_bands.py --calibrate`` prints them).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: window of the local RMS slope [s] (a Mayer-wave period) and its floor G0 [mmHg/s]
SLOPE_WINDOW_S = 10.0
SLOPE_FLOOR = 0.02
#: the levels at which a table holds score quantiles (others are interpolated)
LEVELS = (0.5, 0.68, 0.8, 0.9, 0.95, 0.99)
VARIABLES = ("P", "Psp")


@dataclass(frozen=True)
class ConformalBand:
    """``level``: probability of the central band (0.9); 0 turns it off."""

    level: float = 0.9

    def __post_init__(self):
        if not 0.0 <= self.level < 1.0:
            raise ValueError("band level must be in [0, 1) (0 turns bands off)")
        if 0.0 < self.level < LEVELS[0] or self.level > LEVELS[-1]:
            raise ValueError(f"the conformal band is calibrated for levels "
                             f"{LEVELS[0]:g}-{LEVELS[-1]:g}")


@dataclass(frozen=True)
class ConformalTable:
    """Calibrated scale coefficients (b0, b1, b2) and score quantiles at :data:`LEVELS`,
    per variable ("P", "Psp"); ``source`` says what it was calibrated on."""

    coef: dict
    quantiles: dict
    source: str = ""

    def quantile(self, name: str, level: float) -> float:
        return float(np.interp(level, LEVELS, self.quantiles[name]))


def local_slope_rms(t, x, window_s: float = SLOPE_WINDOW_S) -> np.ndarray:
    """Centred moving RMS [units of x per s] of dx/dt over ``window_s``."""
    from scipy.ndimage import uniform_filter1d

    t = np.asarray(t, float)
    slope = np.gradient(np.asarray(x, float), t)
    dt = float(np.median(np.diff(t)))
    width = max(int(round(window_s / dt)) | 1, 1)
    return np.sqrt(np.maximum(uniform_filter1d(slope**2, width, mode="nearest"), 0.0))


def recording_factor(est) -> float | None:
    """The fourth factor w of the scale, when the estimate records one: the smoothing window
    [s] it was made with (the algebraic inverse), or exp(noise colour) for the amortized
    network (``baroinv.neural.context``: the lag-1 correlation of the noise residual, positive on
    beat-held heart rate, whose sigma_hat overstates the network's error)."""
    extra = getattr(est, "extra", None) or {}
    w = extra.get("smoothing", {}).get("savgol_window_s")
    if w is not None:
        return float(w)
    color = extra.get("context", {}).get("noise_color")
    return None if color is None else float(np.exp(color))


def band_scale(t, x, sigma_bpm: float, coef, factor: float | None = None) -> np.ndarray:
    """The score scale u [mmHg] of estimate ``x`` at each sample, coefficients (b0, b1, b2)
    or (b0, b1, b2, b3) with the fourth factor w = ``factor`` (:func:`recording_factor`)."""
    return _scale_of_slope(local_slope_rms(t, x), sigma_bpm, coef, factor)


def _scale_of_slope(g, sigma_bpm: float, coef, factor: float | None) -> np.ndarray:
    """u from the local RMS slope ``g`` [mmHg/s] (see :func:`band_scale`)."""
    b0, b1, b2 = coef[:3]
    u = np.exp(b0) * max(sigma_bpm, 1e-3) ** b1 * (g + SLOPE_FLOOR) ** b2
    if len(coef) > 3:
        if factor is None:
            raise ValueError("this band's scale needs the estimate's recording factor "
                             "(smoothing window or noise colour)")
        u = u * factor ** coef[3]
    return u


def recording_noise(recording) -> float:
    from baroinv.baroreflex.estimators.noise import estimate_noise_bpm

    return estimate_noise_bpm(recording.H, float(np.median(np.diff(recording.t))))


def attach_conformal_band(est, recording, band: ConformalBand, table: ConformalTable, *,
                          covers: str, metrics_config=None) -> None:
    """Add P_lo/P_hi/Psp_lo/Psp_hi and ``extra["band"]`` to ``est`` (nothing when the band is
    off or the estimate failed)."""
    from baroinv.baroreflex.estimators.bands import band_summary

    if band.level == 0 or not est.ok:
        return
    sigma = recording_noise(recording)
    factor = recording_factor(est)
    bands = {}
    for name in VARIABLES:
        x = getattr(est, name)
        half = table.quantile(name, band.level) * band_scale(est.t, x, sigma, table.coef[name],
                                                             factor)
        bands[f"{name}_lo"], bands[f"{name}_hi"] = x - half, x + half
    est.bands = bands
    est.extra["band"] = band_summary(
        est, recording, level=band.level, metrics_config=metrics_config,
        method="split-conformal, scores |error| / u(noise, local slope) calibrated on "
        f"simulations ({table.source})", noise_bpm=sigma, covers=covers)


def calibrate_table(samples: dict, source: str = "", seed: int = 0,
                    with_factor: bool = False) -> ConformalTable:
    """Fit a :class:`ConformalTable` from ``samples``: scenario -> list of
    (est, mask, sigma_bpm, errors), ``errors[name]`` the |error| of ``est.<name>`` at every
    sample and ``mask`` the scored samples. Every scenario weighs the same. ``with_factor``
    adds the estimates' :func:`recording_factor` as a fourth factor."""
    rng = np.random.default_rng(seed)
    coef, quantiles = {}, {}
    for name in VARIABLES:
        # scored samples of every run: (scenario, slope g, sigma, factor w, |error|)
        scored = [(scenario, local_slope_rms(est.t, getattr(est, name))[m], sigma,
                   recording_factor(est), errors[name][m])
                  for scenario, runs in samples.items() for est, m, sigma, errors in runs]
        X, y, w = [], [], []
        for scenario in samples:
            n_total = sum(g.size for sc, g, *_ in scored if sc == scenario)
            for _, g, sigma, factor, err in (r for r in scored if r[0] == scenario):
                cols = [np.ones(g.size), np.full(g.size, np.log(sigma)), np.log(g + SLOPE_FLOOR)]
                if with_factor:
                    cols.append(np.full(g.size, np.log(factor)))
                X.append(np.column_stack(cols))
                y.append(np.log(err + 1e-3))
                w.append(np.full(g.size, 1.0 / n_total))
        sw = np.sqrt(np.concatenate(w))
        b = np.linalg.lstsq(np.vstack(X) * sw[:, None], np.concatenate(y) * sw, rcond=None)[0]
        coef[name] = tuple(round(float(c), 3) for c in b)
        pooled = np.concatenate([
            rng.choice(np.concatenate([err / _scale_of_slope(g, sigma, coef[name], factor)
                                       for sc, g, sigma, factor, err in scored
                                       if sc == scenario]), 20000)
            for scenario in samples])
        quantiles[name] = tuple(round(float(np.quantile(pooled, lv)), 3) for lv in LEVELS)
    return ConformalTable(coef, quantiles, source)
