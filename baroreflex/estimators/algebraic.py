"""The algebraic left-inverse estimator (paper section IV), the fastest estimator.

    filtered H, dH/dt  ->  Y = dH/dt - delta_H (H0 - H)
                       ->  s = admissible root of Q(s, Y) = 0
                       ->  integrate dP/dt = -a(s) P + b H
                       ->  P_sp = P - logit(s) / alpha_sp

P(0) is the steady state of the pressure equation at the first sample, P(0) = b H(0) / a(s(0)).
An error in P(0) decays like exp(-a t) with 1/a < 2 s, which the metrics' 20 s trim covers.

The pressure ODE is linear in P and integrated with the trapezoidal rule in closed form
(second order, A-stable), H and s taken at the samples.

Samples where Y leaves [-V_H, beta_H] (no root in (0, 1)) or s leaves A_stab are flagged in
``Estimate.flags``; to keep logit(s) finite, s is held inside [eps_sat, 1 - eps_sat] there.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field

import numpy as np
from baroinv.baroreflex.data.recording import Recording
from baroinv.baroreflex.estimators.adaptive import WindowChoice, adaptive_preprocess
from baroinv.baroreflex.estimators.algebraic_band import attach_band
from baroinv.baroreflex.estimators.conformal import ConformalBand
from baroinv.baroreflex.estimators.finish import finish_estimate
from baroinv.baroreflex.estimators.metrics import MetricsConfig
from baroinv.baroreflex.estimators.preprocess import PreprocessConfig, filter_heart_rate
from baroinv.baroreflex.estimators.result import FLAG_DESPIKED, Estimate
from baroinv.baroreflex.model.equations import logit, pressure_decay_rate
from baroinv.baroreflex.model.left_inverse import (
    D,
    Margins,
    Y_of,
    admissibility_of,
    admissible_root,
    in_A_stab,
    in_CLI,
)
from baroinv.baroreflex.model.parameters import Parameters
from baroinv.baroreflex.model.units import hz_to_bpm

METHOD = "algebraic"
#: s is never closer than this to 0 or 1, whatever eps_sat, so logit(s) stays finite.
S_FLOOR = 1e-9


@dataclass(frozen=True)
class AlgebraicConfig:
    """Settings of the algebraic inverse. ``window``: how the smoothing window is chosen
    (per recording from the data by default, :mod:`baroinv.baroreflex.estimators.adaptive`; with
    ``window.adaptive = false`` ``preprocess.savgol_window_s`` is used as given)."""

    preprocess: PreprocessConfig = field(default_factory=PreprocessConfig)
    window: WindowChoice = field(default_factory=WindowChoice)
    margins: Margins = field(default_factory=Margins)
    metrics: MetricsConfig = field(default_factory=MetricsConfig)
    #: split-conformal credible band (:mod:`baroinv.baroreflex.estimators.algebraic_band`); level 0
    #: turns it off
    band: ConformalBand = field(default_factory=ConformalBand)

    def to_dict(self) -> dict:
        return asdict(self)


def integrate_pressure(t, s, H, p: Parameters, P0: float | None = None) -> np.ndarray:
    """Solve dP/dt = -a(s) P + b H on the samples ``t`` [s] (H in s^-1) -> P [mmHg]."""
    a = pressure_decay_rate(s, p)
    forcing = p.b * H
    P = np.empty_like(H)
    P[0] = forcing[0] / a[0] if P0 is None else P0
    half_dt = 0.5 * np.diff(t)
    # P[k+1] (1 + h a[k+1]) = P[k] (1 - h a[k]) + h (f[k] + f[k+1]),  h = dt/2
    gain = (1.0 - half_dt * a[:-1]) / (1.0 + half_dt * a[1:])
    drive = half_dt * (forcing[:-1] + forcing[1:]) / (1.0 + half_dt * a[1:])
    for k in range(H.size - 1):
        P[k + 1] = gain[k] * P[k] + drive[k]
    return P


def invert(t, H, dH, p: Parameters, margins: Margins) -> dict:
    """The left-inverse on arrays: H [s^-1], dH/dt [s^-2] -> s, Y, D, P, Psp and masks."""
    Y = Y_of(H, dH, p)
    s_raw = admissible_root(Y, p)
    cli = in_CLI(s_raw, Y, p)
    stab = in_A_stab(s_raw, Y, p, margins)
    floor = max(margins.eps_sat, S_FLOOR)
    s = np.clip(s_raw, floor, 1.0 - floor)
    P = integrate_pressure(t, s, H, p)
    return {
        "Y": Y,
        "s": s,
        "s_raw": s_raw,
        "D": D(s, Y, p),
        "P": P,
        "Psp": P - logit(s) / p.alpha_sp,
        "in_CLI": cli,
        "in_A_stab": stab,
    }


def estimate(
    recording: Recording, params: Parameters | None = None, config: AlgebraicConfig | None = None
) -> Estimate:
    """Reconstruct P and P_sp of ``recording`` with the algebraic left-inverse."""
    p = params or Parameters()
    cfg = config or AlgebraicConfig()
    start = time.perf_counter()
    pre, choice = adaptive_preprocess(recording, cfg.preprocess, cfg.window)
    f = filter_heart_rate(recording, pre)
    r = invert(f.t, f.H, f.dH, p, cfg.margins)
    seconds = time.perf_counter() - start
    report = admissibility_of(f.t, f.H, r["Y"], r["s_raw"], p, cfg.margins)
    held = (f"longest run outside A_stab {report.longest_violation_s:.1f} s at t = "
            f"{report.longest_violation_start_s:.1f} s; s held in [{cfg.margins.eps_sat:g}, "
            f"{1 - cfg.margins.eps_sat:g}] there" if report.longest_violation_s > 0 else "")
    est = finish_estimate(
        recording, method=METHOD, t=f.t, H=hz_to_bpm(f.H), P=r["P"], Psp=r["Psp"], s=r["s"],
        Y=r["Y"], params=p, margins=cfg.margins, config=cfg, seconds=seconds, message=held,
        flags=np.where(f.despiked, int(FLAG_DESPIKED), 0), admissibility=report,
        s_data=r["s_raw"],
        extra={"despiked_samples": int(f.despiked.sum()), "resampled": f.resampled,
               "smoothing": choice})
    attach_band(est, recording, cfg.band, cfg.metrics)
    return est
