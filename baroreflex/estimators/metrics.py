"""Accuracy metrics.

    SMAPE = mean(2 |x - x_hat| / (|x| + |x_hat|))        (a fraction, not a percentage)
    NRMSE = RMSE(x, x_hat) / (max(x) - min(x))            (range of the truth)

Both are computed over a trimmed interval: the first ``trim_start_s`` (default 20 s, which
covers the estimators' start-up transient: P relaxes with time constants under 2 s) and the
last ``trim_end_s`` (default 5 s, filter edge effects) are left out, of every gap-free
segment when t has gaps (``recording.gap_limit``), and samples flagged ``FLAG_GAP`` never
count. Each score comes with
that of a constant predictor, the mean of the truth over the same interval: SMAPE flatters
(a constant already scores about 0.03 on H), so a score means little without it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from baroinv.baroreflex.data.recording import gap_starts
from baroinv.baroreflex.estimators.result import FLAG_GAP


@dataclass(frozen=True)
class MetricsConfig:
    trim_start_s: float = 20.0
    trim_end_s: float = 5.0


def smape(x, x_hat) -> float:
    """NaN when ``x_hat`` is not finite: an invented number (0 for NaN) would look perfect."""
    x, x_hat = np.asarray(x, float), np.asarray(x_hat, float)
    if not np.all(np.isfinite(x_hat)):
        return float("nan")
    denom = np.abs(x) + np.abs(x_hat)
    ratio = np.divide(2.0 * np.abs(x - x_hat), denom, out=np.zeros_like(denom), where=denom > 0)
    return float(np.mean(ratio))


def nrmse(x, x_hat) -> float:
    x, x_hat = np.asarray(x, float), np.asarray(x_hat, float)
    if not np.all(np.isfinite(x_hat)):
        return float("nan")
    span = float(np.max(x) - np.min(x))
    rmse = float(np.sqrt(np.mean((x - x_hat) ** 2)))
    return rmse / span if span > 0 else float("inf")


def scored_mask(t, cfg: MetricsConfig | None = None, flags=None) -> np.ndarray:
    """Samples that are scored: every gap-free segment of ``t`` (``recording.gap_limit``)
    trimmed at both ends, without the samples flagged ``FLAG_GAP``."""
    cfg = cfg or MetricsConfig()
    t = np.asarray(t, float)
    mask = np.zeros(t.size, dtype=bool)
    cuts = [0, *(gap_starts(t) + 1).tolist(), t.size]
    for a, b in zip(cuts[:-1], cuts[1:], strict=True):
        seg = t[a:b]
        mask[a:b] = (seg >= seg[0] + cfg.trim_start_s) & (seg <= seg[-1] - cfg.trim_end_s)
    if mask.sum() < 2:
        mask[:] = True
    if flags is not None:
        mask &= (np.asarray(flags, int) & FLAG_GAP) == 0
    return mask


def score(t, truth, estimate, cfg: MetricsConfig | None = None, flags=None) -> dict:
    """SMAPE and NRMSE of ``estimate`` against ``truth`` and of the constant predictor.

    An estimate that is not finite on the scored samples is not scored: its scores are NaN
    and ``error`` says why."""
    m = scored_mask(t, cfg, flags)
    x, x_hat = np.asarray(truth, float)[m], np.asarray(estimate, float)[m]
    const = np.full_like(x, x.mean())
    out = {
        "smape": smape(x, x_hat),
        "nrmse": nrmse(x, x_hat),
        "constant_smape": smape(x, const),
        "constant_nrmse": nrmse(x, const),
        "n_scored": int(m.sum()),
    }
    bad = int(np.sum(~np.isfinite(x_hat)))
    if bad:
        out["error"] = f"estimate not finite at {bad} of {x_hat.size} scored samples"
    return out


def score_estimate(recording, est, cfg: MetricsConfig | None = None) -> dict:
    """Scores of H (against the measured H) and of P, Psp where the recording has them.

    The estimate may live on a resampled grid; truth is interpolated onto it (only within
    segments: samples bordering a gap are not scored).
    """
    out = {}
    flags = getattr(est, "flags", None)
    for name in ("H", "P", "Psp"):
        truth = getattr(recording, name)
        if truth is None:
            continue
        on_grid = np.interp(est.t, recording.t, truth)
        out[name] = score(est.t, on_grid, getattr(est, name), cfg, flags)
    return out
