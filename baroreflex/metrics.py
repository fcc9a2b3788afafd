"""Accuracy metrics.

    SMAPE = mean(2 |x - x_hat| / (|x| + |x_hat|))        (a fraction, not a percentage)
    NRMSE = RMSE(x, x_hat) / (max(x) - min(x))            (range of the truth)

Both are computed over a trimmed interval: the first ``trim_start_s`` (default 20 s, which
covers the estimators' start-up transient: P relaxes with time constants under 2 s) and the
last ``trim_end_s`` (default 5 s, filter edge effects) are left out. Each score comes with
that of a constant predictor, the mean of the truth over the same interval: SMAPE flatters
(a constant already scores about 0.03 on H), so a score means little without it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class MetricsConfig:
    trim_start_s: float = 20.0
    trim_end_s: float = 5.0


def smape(x, x_hat) -> float:
    x, x_hat = np.asarray(x, float), np.asarray(x_hat, float)
    denom = np.abs(x) + np.abs(x_hat)
    ratio = np.divide(2.0 * np.abs(x - x_hat), denom, out=np.zeros_like(denom), where=denom > 0)
    return float(np.mean(ratio))


def nrmse(x, x_hat) -> float:
    x, x_hat = np.asarray(x, float), np.asarray(x_hat, float)
    span = float(np.max(x) - np.min(x))
    rmse = float(np.sqrt(np.mean((x - x_hat) ** 2)))
    return rmse / span if span > 0 else float("inf")


def scored_mask(t, cfg: MetricsConfig | None = None) -> np.ndarray:
    cfg = cfg or MetricsConfig()
    t = np.asarray(t, float)
    mask = (t >= t[0] + cfg.trim_start_s) & (t <= t[-1] - cfg.trim_end_s)
    return mask if mask.sum() >= 2 else np.ones_like(t, dtype=bool)


def score(t, truth, estimate, cfg: MetricsConfig | None = None) -> dict:
    """SMAPE and NRMSE of ``estimate`` against ``truth`` and of the constant predictor."""
    m = scored_mask(t, cfg)
    x, x_hat = np.asarray(truth, float)[m], np.asarray(estimate, float)[m]
    const = np.full_like(x, x.mean())
    return {
        "smape": smape(x, x_hat),
        "nrmse": nrmse(x, x_hat),
        "constant_smape": smape(x, const),
        "constant_nrmse": nrmse(x, const),
        "n_scored": int(m.sum()),
    }


def score_estimate(recording, est, cfg: MetricsConfig | None = None) -> dict:
    """Scores of H (against the measured H) and of P, Psp where the recording has them.

    The estimate may live on a resampled grid; truth is interpolated onto it.
    """
    out = {}
    for name in ("H", "P", "Psp"):
        truth = getattr(recording, name)
        if truth is None:
            continue
        on_grid = np.interp(est.t, recording.t, truth)
        out[name] = score(est.t, on_grid, getattr(est, name), cfg)
    return out
