"""Credible bands of the amortized PIISNE: split-conformal with a locally adaptive scale
(:mod:`baroinv.baroreflex.estimators.conformal`: scores |error| / u, u from the recording's
noise level, the local slope of the estimate and the noise's colour from the network's
context).

Calibration (``python -m baroinv.comparisons.bench.conformal_bands --method piisne_amortized
--calibrate``): 6 recordings of 600 s per scenario (slow, fast, beats, noisy, mismatch with
its true parameters; seeds 900, 901), every scenario weighted equally. Held-out coverage is
printed by the same script without ``--calibrate`` (seeds 910, 911).
"""

from __future__ import annotations

from baroinv.baroreflex.estimators.conformal import (
    ConformalBand,
    ConformalTable,
    attach_conformal_band,
)

__all__ = ["ConformalBand", "TABLE", "attach_band", "score_quantiles"]

TABLE = ConformalTable(
    coef={"Psp": (-1.404, 0.664, 0.308, -1.019), "P": (-1.663, 0.714, 0.29, -0.863)},
    quantiles={"Psp": (1.256, 1.853, 2.378, 3.072, 3.678, 4.992),
               "P": (1.252, 1.829, 2.35, 3.018, 3.639, 4.832)},
    source="slow, fast, beats, noisy, mismatch; seeds 900, 901")


def score_quantiles(level: float) -> tuple[float, float]:
    """(q_P, q_Psp) at ``level``, interpolated in the calibration table."""
    return TABLE.quantile("P", level), TABLE.quantile("Psp", level)


def attach_band(est, recording, band: ConformalBand, metrics_config=None) -> None:
    """Add P_lo/P_hi/Psp_lo/Psp_hi and ``extra["band"]`` to an amortized estimate."""
    attach_conformal_band(est, recording, band, TABLE, metrics_config=metrics_config,
                          covers="noise and the network's error on the training scenarios; "
                          "levels rest on the given parameters")
