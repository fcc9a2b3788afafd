"""Credible bands of the algebraic inverse: split-conformal with a locally adaptive scale
(:mod:`baroreflex.conformal`), cheap (a moving RMS and a table look-up per sample).

Calibration (``python -m comparisons.bench_conformal_bands --method algebraic --calibrate``):
6 recordings of 600 s per scenario (slow, fast, beats, noisy, mismatch with its true
parameters; seeds 900, 901), every scenario weighted equally; the adaptive smoothing window
as by default. Held-out coverage: the same script without ``--calibrate`` (seeds 910, 911).
"""

from __future__ import annotations

from baroreflex.conformal import ConformalTable, attach_conformal_band

TABLE = ConformalTable(
    coef={"Psp": (-1.017, 1.033, 0.421), "P": (-1.295, 1.060, 0.385)},
    quantiles={"Psp": (1.232, 1.869, 2.493, 3.321, 4.075, 5.781),
               "P": (1.218, 1.837, 2.448, 3.290, 4.009, 5.619)},
    source="slow, fast, beats, noisy, mismatch; seeds 900, 901")


def attach_band(est, recording, band, metrics_config=None) -> None:
    """Add P_lo/P_hi/Psp_lo/Psp_hi and ``extra["band"]`` to an algebraic estimate."""
    attach_conformal_band(est, recording, band, TABLE, metrics_config=metrics_config,
                          covers="noise and the inverse's error on the calibration "
                          "scenarios; levels rest on the given parameters")
