"""Why data cannot be explained by the model, in time ranges a user can act on."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from baroinv.baroreflex.model.left_inverse import Margins, runs
from baroinv.baroreflex.model.parameters import Parameters


@dataclass(frozen=True)
class Violation:
    """A run of samples [start, stop) whose data violate a left-invertibility condition."""

    start: int
    stop: int
    t_start: float
    t_stop: float
    text: str

    @property
    def duration(self) -> float:
        return self.t_stop - self.t_start

    def describe(self) -> str:
        return f"{self.text} during {self.t_start:.1f}-{self.t_stop:.1f} s"


def data_violations(t, H, Y, s, p: Parameters, margins: Margins) -> list[Violation]:
    """Runs where filtered data H [s^-1] (Y [s^-2], s) leave C_LI or A_stab, with a reason."""
    lo, hi = p.reachable_band_bpm()
    H_bpm = H * 60.0
    dt = float(t[1] - t[0])
    found = []
    checks = [
        (Y < -p.V_H, lambda a, b: (
            f"H below the reachable band {lo:.1f} bpm: -V_H <= Y cannot hold"
            if np.median(H_bpm[a:b]) < lo else
            "H falls faster than the vagal limit allows: -V_H <= Y cannot hold")),
        (Y > p.beta_H, lambda a, b: (
            f"H above the reachable band {hi:.1f} bpm: Y <= beta_H cannot hold"
            if np.median(H_bpm[a:b]) > hi else
            "H rises faster than the sympathetic limit allows: Y <= beta_H cannot hold")),
        (((s < margins.eps_sat) | (s > 1 - margins.eps_sat)) & (Y >= -p.V_H) & (Y <= p.beta_H),
         lambda a, b: f"baroreflex saturated (s outside [{margins.eps_sat:g}, "
                      f"{1 - margins.eps_sat:g}]): A_stab cannot hold"),
    ]
    for mask, text in checks:
        for a, b in runs(mask):
            found.append(Violation(a, b, float(t[a]), float(t[b - 1] + dt), text(a, b)))
    return sorted(found, key=lambda v: v.start)


def misfit_runs(t, residual_sigma, window_s: float, threshold: float = 3.0):
    """Runs where the running RMS of the normalised H residual exceeds ``threshold``."""
    dt = float(t[1] - t[0])
    n = max(1, int(round(window_s / dt)))
    kernel = np.ones(n) / n
    rms = np.sqrt(np.convolve(residual_sigma**2, kernel, mode="same"))
    return [(a, b, float(rms[a:b].max())) for a, b in runs(rms > threshold)]
