"""Credible bands of the amortized PIISNE: split-conformal with a locally adaptive scale
(:mod:`baroreflex.conformal`: scores |error| / u, u from the recording's noise level and the
local slope of the estimate).

Calibration (``python -m comparisons.bench_conformal_bands --method piisne_amortized
--calibrate``): 6 recordings of 600 s per scenario (slow, fast, beats, noisy, mismatch with
its true parameters; seeds 900, 901), every scenario weighted equally. Held-out coverage is
printed by the same script without ``--calibrate`` (seeds 910, 911).
"""

from __future__ import annotations

from baroreflex.conformal import ConformalBand, ConformalTable, attach_conformal_band

__all__ = ["ConformalBand", "TABLE", "attach_band", "score_quantiles"]

TABLE = ConformalTable(
    coef={"Psp": (-1.034, 0.785, 0.466), "P": (-1.285, 0.803, 0.429)},
    quantiles={"Psp": (1.251, 1.857, 2.438, 3.201, 3.85, 5.232),
               "P": (1.224, 1.836, 2.398, 3.153, 3.836, 5.147)},
    source="slow, fast, beats, noisy, mismatch; seeds 900, 901")


def score_quantiles(level: float) -> tuple[float, float]:
    """(q_P, q_Psp) at ``level``, interpolated in the calibration table."""
    return TABLE.quantile("P", level), TABLE.quantile("Psp", level)


def attach_band(est, recording, band: ConformalBand, metrics_config=None) -> None:
    """Add P_lo/P_hi/Psp_lo/Psp_hi and ``extra["band"]`` to an amortized estimate."""
    attach_conformal_band(est, recording, band, TABLE, metrics_config=metrics_config,
                          covers="noise and the network's error on the training scenarios; "
                          "levels rest on the given parameters")
