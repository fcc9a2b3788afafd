"""Regularisation chosen from the data: the smoothing window and the OCP's lambda.

**Smoothing window (algebraic and quasi-static inverses).** Generalised cross-validation
(GCV) of the Savitzky-Golay smoother itself, on interleaved sub-series: the samples are split
into the m = round(``step_s`` / dt) sub-series of every m-th sample (0.4 s apart), and

    GCV(w) = sum over sub-series of mean(r_w^2) / (1 - g_0(w))^2,   r_w = x - SG_w(x)

is evaluated for every window w [s] on a log-spaced grid; the window with the smallest GCV is
taken. GCV estimates the prediction error of H at a left-out sample; on the full 5 Hz series
it chooses the smallest window on heart rate formed from beat times, whose sample-and-hold
noise is correlated over about one beat, so neighbours predict the noise. On sub-series
0.4 s apart that correlation is mostly gone (GCV on the full series, Mallows' C_p and
h-block CV were each worse: docs/measurements.md). The samples are despiked first (Hampel,
as in the preprocessing). Cost: a few ms for 7500 samples.

**OCP regularisation weight.** lambda follows from the same window, lambda = lam_ref
(w / w_ref)^lam_exponent: the window measures how fast this recording's heart rate moves
against its noise, which is what the total variation of the P_sp slope must let through.
The constants were fitted across scenario classes (seeds 100 and 200). No extra NLP solve
is needed, so the choice costs the same few milliseconds on 3k or 30k samples.

Both choices are deterministic functions of the data.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from baroinv.baroreflex.estimators.preprocess import hampel, odd_window
from scipy.signal import savgol_coeffs, savgol_filter

DEFAULT_GRID_S = (1.6, 2.0, 2.5, 3.2, 4.0, 5.0, 6.4, 8.0, 10.0, 12.7, 16.0, 20.0, 25.0,
                  32.0, 40.0)


@dataclass(frozen=True)
class WindowChoice:
    """How the Savitzky-Golay window is chosen.

    Attributes:
        adaptive: choose it per recording (GCV on sub-series); False keeps
            ``preprocess.savgol_window_s``.
        grid_s: candidate windows [s].
        step_s: spacing [s] of the interleaved sub-series GCV is evaluated on.
        factor: the chosen window is the GCV window times this (clipped to the grid).
        beat_held_min_s: when set [s], and the noise's colour says the heart rate's error is
            held over beats (:func:`baroinv.baroreflex.estimators.noise.residual_lag1` of
            the heart rate before despiking, positive), candidates shorter than this are
            dropped (if any remain):
            the held error is correlated over a beat and passes the sub-series as signal.
    """

    adaptive: bool = True
    grid_s: tuple[float, ...] = DEFAULT_GRID_S
    step_s: float = 0.4
    factor: float = 1.0
    beat_held_min_s: float | None = None

    def __post_init__(self):
        if not self.grid_s or min(self.grid_s) <= 0 or self.step_s < 0 or not self.factor > 0:
            raise ValueError("need a positive grid_s, step_s >= 0 and factor > 0")
        if self.beat_held_min_s is not None and not self.beat_held_min_s > 0:
            raise ValueError("beat_held_min_s must be > 0 (or None)")

    def to_dict(self) -> dict:
        return asdict(self)


def gcv_curve(H_bpm: np.ndarray, dt: float, grid_s, step_s: float = 0.4,
              order: int = 3) -> np.ndarray:
    """GCV score [bpm^2] of each window in ``grid_s`` [s], summed over the interleaved
    sub-series ``step_s`` apart (inf where a window does not fit)."""
    H = np.asarray(H_bpm, float)
    m = max(1, int(round(step_s / dt)))
    dtm = dt * m
    scores = np.zeros(len(grid_s))
    for offset in range(m):
        x = H[offset::m]
        for i, w in enumerate(grid_s):
            n = odd_window(w, dtm, order + 2)
            if 3 * n > x.size:
                scores[i] = np.inf
                continue
            g0 = savgol_coeffs(n, order)[n // 2]
            r = (x - savgol_filter(x, n, order))[n:x.size - n]
            scores[i] += float(np.mean(r * r)) / (1.0 - g0) ** 2
    return scores


def choose_window_s(H_bpm: np.ndarray, dt: float, choice: WindowChoice | None = None,
                    despike: bool = True) -> tuple[float, dict]:
    """The smoothing window [s] for heart rate ``H_bpm`` [bpm] sampled every ``dt`` [s].

    Returns the window and a record of the choice for the estimate's JSON.
    """
    c = choice or WindowChoice()
    H = np.asarray(H_bpm, float)
    grid, colour_record = c.grid_s, {}
    if c.beat_held_min_s is not None:
        from baroinv.baroreflex.estimators.noise import held_over_beats, residual_lag1

        colour = residual_lag1(H, dt)
        longer = tuple(g for g in grid if g >= c.beat_held_min_s)
        if held_over_beats(colour) and longer:
            grid = longer
        colour_record = {"noise_color": colour, "candidates_from_s": float(min(grid))}
    if despike and H.size > 25:
        H, _ = hampel(H, odd_window(4.0, dt, 3), 3.0, 5.0)
    scores = gcv_curve(H, dt, grid, c.step_s)
    finite = np.isfinite(scores)
    w_gcv = float(grid[int(np.argmin(np.where(finite, scores, np.inf)))]) if finite.any() \
        else float(min(grid))
    w = float(np.clip(w_gcv * c.factor, min(grid), max(grid)))
    return w, {"savgol_window_s": w, "gcv_window_s": w_gcv,
               "gcv_scores": {f"{g:g}": (float(s) if np.isfinite(s) else None)
                              for g, s in zip(grid, scores, strict=True)}, **colour_record}


def lambda_from_window(window_s: float, lam_ref: float, w_ref_s: float,
                       exponent: float) -> float:
    """lambda = lam_ref (window_s / w_ref_s)^exponent."""
    return float(lam_ref * (window_s / w_ref_s) ** exponent)


def adaptive_preprocess(recording, preprocess, choice: WindowChoice | None):
    """The preprocessing settings for ``recording``: ``preprocess`` with its Savitzky-Golay
    window chosen from the data when ``choice.adaptive`` (else unchanged).

    Returns (PreprocessConfig, record of the choice for the estimate's JSON).
    """
    from dataclasses import replace

    from baroinv.baroreflex.estimators.preprocess import resample_uniform

    if choice is None or not choice.adaptive:
        return preprocess, {"savgol_window_s": preprocess.savgol_window_s,
                            "window_chosen_from_data": False}
    rec, _ = resample_uniform(recording, preprocess.fs_hz)
    w, info = choose_window_s(rec.H, float(rec.t[1] - rec.t[0]), choice, preprocess.despike)
    return replace(preprocess, savgol_window_s=w), {**info, "window_chosen_from_data": True}
