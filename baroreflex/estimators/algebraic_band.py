"""Credible bands of the algebraic inverse: split-conformal with a locally adaptive scale
(:mod:`baroinv.baroreflex.estimators.conformal`), cheap (a moving RMS and a table look-up per
sample).

Calibration (``python -m baroinv.comparisons.bench.conformal_bands --method algebraic
--calibrate``):
6 recordings of 600 s per scenario (slow, fast, beats, noisy, mismatch with its true
parameters; seeds 900, 901), every scenario weighted equally; the adaptive smoothing window
as by default, and the scale follows it (fourth coefficient,
:mod:`baroinv.baroreflex.estimators.conformal`).
Held-out coverage: the same script without ``--calibrate`` (seeds 910, 911).
"""

from __future__ import annotations

from baroinv.baroreflex.estimators.conformal import ConformalTable, attach_conformal_band

TABLE = ConformalTable(
    coef={"Psp": (-1.342, 0.931, 0.490, 0.155), "P": (-1.594, 0.957, 0.448, 0.155)},
    quantiles={"Psp": (1.234, 1.874, 2.496, 3.321, 4.064, 5.703),
               "P": (1.220, 1.840, 2.448, 3.276, 4.008, 5.529)},
    source="slow, fast, beats, noisy, mismatch; seeds 900, 901; scale with the window")


def attach_band(est, recording, band, metrics_config=None) -> None:
    """Add P_lo/P_hi/Psp_lo/Psp_hi and ``extra["band"]`` to an algebraic estimate."""
    attach_conformal_band(est, recording, band, TABLE, metrics_config=metrics_config,
                          covers="noise and the inverse's error on the calibration "
                          "scenarios; levels rest on the given parameters")
