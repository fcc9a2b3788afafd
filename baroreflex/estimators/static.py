"""The quasi-static inverse: the floor every dynamic estimator must beat.

Setting dH/dt = 0 and dP/dt = 0 in the model, sample by sample:

    Y   = -delta_H (H0 - H)                     (dH/dt = 0)
    s   = admissible root of Q(s, Y) = 0
    P   = b H / a(s)                            (dP/dt = 0)
    P_sp = P - logit(s) / alpha_sp

On an equilibrium of a constant set-point this is exact; on moving data it ignores every
dynamic term, so its error grows with how fast H moves. H is the shared preprocessing's
smoothed heart rate, its window chosen from the data as for the algebraic inverse (GCV,
:mod:`baroinv.baroreflex.estimators.adaptive`) but from candidates of at least
``MIN_WINDOW_S`` (5 s): heart-rate changes faster than the reflex's own dynamics are not
set-point changes to a formula that ignores those dynamics, and GCV (which predicts H, not
P_sp) keeps them. Where the error is mostly held over beats (noise colour,
:func:`baroinv.baroreflex.estimators.noise.residual_lag1`, positive) the floor is
``BEAT_HELD_MIN_WINDOW_S`` (8 s): the held error is correlated over a beat and passes GCV's
0.4 s sub-series as signal. Both floors keep the formula close to its oracle window on every
scenario class (docs/measurements.md, "baroreflex/estimators/static.py").
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field

import numpy as np
from baroinv.baroreflex.data.recording import Recording
from baroinv.baroreflex.estimators.adaptive import DEFAULT_GRID_S, WindowChoice, adaptive_preprocess
from baroinv.baroreflex.estimators.finish import finish_estimate
from baroinv.baroreflex.estimators.metrics import MetricsConfig
from baroinv.baroreflex.estimators.preprocess import PreprocessConfig, filter_heart_rate
from baroinv.baroreflex.estimators.result import FLAG_DESPIKED, Estimate
from baroinv.baroreflex.model.equations import logit, pressure_decay_rate
from baroinv.baroreflex.model.left_inverse import (
    D,
    Margins,
    Y_of,
    admissible_root,
    in_A_stab,
    in_CLI,
)
from baroinv.baroreflex.model.parameters import Parameters
from baroinv.baroreflex.model.units import hz_to_bpm

METHOD = "static"
S_FLOOR = 1e-9
#: smallest candidate smoothing window [s], and on beat-held heart rate (module docstring)
MIN_WINDOW_S = 5.0
BEAT_HELD_MIN_WINDOW_S = 8.0


def _static_window() -> WindowChoice:
    return WindowChoice(grid_s=tuple(w for w in DEFAULT_GRID_S if w >= MIN_WINDOW_S),
                        beat_held_min_s=BEAT_HELD_MIN_WINDOW_S)


@dataclass(frozen=True)
class StaticConfig:
    """As :class:`baroinv.baroreflex.estimators.algebraic.AlgebraicConfig`; the window's candidates
    start at :data:`MIN_WINDOW_S`, and at :data:`BEAT_HELD_MIN_WINDOW_S` where the noise's
    colour says the heart rate is held over each beat (``window.beat_held_min_s``)."""

    preprocess: PreprocessConfig = field(default_factory=PreprocessConfig)
    window: WindowChoice = field(default_factory=_static_window)
    margins: Margins = field(default_factory=Margins)
    metrics: MetricsConfig = field(default_factory=MetricsConfig)

    def to_dict(self) -> dict:
        return asdict(self)


def steady_state(H, p, s_floor: float, xp=np) -> tuple:
    """(Y, s_raw, s, P, P_sp) of the steady state that holds heart rate H [s^-1]: Y with
    dH/dt = 0, s its admissible root (clipped to [s_floor, 1 - s_floor]), P with dP/dt = 0.
    ``xp`` is numpy or torch (the amortized network's backbone uses the same lines)."""
    Y = Y_of(H, 0.0 * H, p)
    s_raw = admissible_root(Y, p, xp)
    s = xp.clip(s_raw, s_floor, 1.0 - s_floor)
    P = p.b * H / pressure_decay_rate(s, p)
    return Y, s_raw, s, P, P - logit(s, xp) / p.alpha_sp


def static_invert(H, p: Parameters, margins: Margins | None = None) -> dict:
    """Quasi-static inverse of heart rate H [s^-1] -> s, Y, D, P, Psp [mmHg] and masks."""
    m = margins or Margins()
    Y, s_raw, s, P, Psp = steady_state(np.asarray(H, float), p, max(m.eps_sat, S_FLOOR))
    return {"Y": Y, "s": s, "s_raw": s_raw, "D": D(s, Y, p), "P": P, "Psp": Psp,
            "in_CLI": in_CLI(s_raw, Y, p), "in_A_stab": in_A_stab(s_raw, Y, p, m)}


def estimate(recording: Recording, params: Parameters | None = None,
             config: StaticConfig | None = None) -> Estimate:
    """Reconstruct P and P_sp of ``recording`` with the quasi-static inverse."""
    p = params or Parameters()
    cfg = config or StaticConfig()
    start = time.perf_counter()
    pre, choice = adaptive_preprocess(recording, cfg.preprocess, cfg.window)
    f = filter_heart_rate(recording, pre)
    r = static_invert(f.H, p, cfg.margins)
    return finish_estimate(
        recording, method=METHOD, t=f.t, H=hz_to_bpm(f.H), P=r["P"], Psp=r["Psp"], s=r["s"],
        Y=r["Y"], params=p, margins=cfg.margins, config=cfg,
        seconds=time.perf_counter() - start, message="quasi-static inverse",
        flags=np.where(f.despiked, int(FLAG_DESPIKED), 0), s_data=r["s_raw"],
        extra={"despiked_samples": int(f.despiked.sum()), "smoothing": choice})
