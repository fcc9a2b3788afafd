"""The one finish step every estimator ends with: per-sample flags (C_LI, A_stab, bounds),
the status and message, the admissibility report, and the score against ground truth."""

from __future__ import annotations

import numpy as np
from baroinv.baroreflex.estimators.metrics import score_estimate
from baroinv.baroreflex.estimators.result import BOUND_RUN_S, Estimate, Flag, Status
from baroinv.baroreflex.model.left_inverse import D as D_of
from baroinv.baroreflex.model.left_inverse import admissibility_of, in_A_stab, in_CLI, runs
from baroinv.baroreflex.model.units import bpm_to_hz


def finish_estimate(recording, *, method: str, t, H, P, Psp, s, Y, params, margins, config,
                    seconds: float, message: str = "", flags=None, admissibility=None,
                    check_admissibility: bool = True, s_data=None,
                    iterations: int | None = None, extra: dict | None = None,
                    metrics_config=None, P_min: float | None = None) -> Estimate:
    """The one finish step of every estimator: flags, status, admissibility, metrics.

    Args (arrays on the estimate's grid t [s]): H [bpm], P, Psp [mmHg], s, Y [s^-2].
        margins: the A_stab margins the method was given; samples outside C_LI / A_stab are
            flagged when ``check_admissibility`` (methods whose constraints guarantee it,
            like the OCP, pass False and report artefact runs through ``flags``).
        s_data: for methods that hold s inside A_stab (algebraic, static): the unclipped
            root the data give; C_LI / A_stab flags and the default report come from it.
        flags: method-specific per-sample bits (e.g. despiked samples), ORed in.
        admissibility: the method's own report of the *data* (e.g. from the raw root s);
            by default that of (s, Y) here.
        message: what the method says; a count of flagged samples is appended.
        metrics_config: a :class:`baroinv.baroreflex.estimators.metrics.MetricsConfig` (default:
        the config's
            ``metrics`` field, else the defaults).
        P_min: the method's lower bound on P [mmHg], if it has one (for ON_BOUND).
    """
    t, H, P, Psp, s, Y = (np.asarray(x, float) for x in (t, H, P, Psp, s, Y))
    bits = np.zeros(t.size, int) if flags is None else np.asarray(flags, int).copy()
    s_checked = s if s_data is None else np.asarray(s_data, float)
    if check_admissibility:
        bits |= np.where(in_CLI(s_checked, Y, params), 0, int(Flag.OUTSIDE_CLI))
        bits |= np.where(in_A_stab(s_checked, Y, params, margins), 0,
                         int(Flag.OUTSIDE_A_STAB))
    if admissibility is None:
        admissibility = admissibility_of(t, bpm_to_hz(H), Y, s_checked, params,
                                         margins).to_dict()
    elif hasattr(admissibility, "to_dict"):
        admissibility = admissibility.to_dict()
    on_bound = _long_runs(t, _at_bound(s, P, margins, P_min), BOUND_RUN_S)
    bits |= np.where(on_bound, int(Flag.ON_BOUND), 0)
    outside = (bits & int(Flag.OUTSIDE_CLI | Flag.OUTSIDE_A_STAB)) != 0
    n_out = int(outside.sum())
    notes = [message] if message else []
    if n_out:
        notes.append(f"{n_out} of {t.size} samples ({100 * n_out / t.size:.1f} %) outside "
                     f"A_stab or C_LI (eps_sat {margins.eps_sat:g}, eps_deg "
                     f"{margins.eps_deg:g}), flagged")
    elif not notes:
        notes.append("all samples inside A_stab")
    if on_bound.any():
        notes.append(f"on a bound (P at P_min or s at its margin) for "
                     f"{_seconds(t, on_bound):.1f} s in runs over {BOUND_RUN_S:g} s: the "
                     "constraint, not the data, sets the values there (flagged)")
    est = Estimate(t=t, H=H, P=P, Psp=Psp, s=s, Y=Y, D=D_of(s, Y, params), flags=bits,
                   method=method,
                   status=Status.FLAGGED if n_out or on_bound.any() else Status.SUCCESS,
                   message="; ".join(notes), seconds=seconds, iterations=iterations,
                   admissibility=admissibility,
                   config=config.to_dict() if hasattr(config, "to_dict") else dict(config or {}),
                   params=params.to_dict(), extra=dict(extra or {}))
    if metrics_config is None:
        metrics_config = getattr(config, "metrics", None)
    if recording is not None:
        est.metrics = score_estimate(recording, est, metrics_config)
    return est


def _at_bound(s, P, margins, P_min) -> np.ndarray:
    tol = 1e-3 * margins.eps_sat + 1e-6
    at = (s <= margins.eps_sat + tol) | (s >= 1.0 - margins.eps_sat - tol)
    if P_min is not None:
        at |= P <= P_min + 1e-3
    return at


def _long_runs(t, mask, min_s: float) -> np.ndarray:
    """``mask`` restricted to its runs lasting longer than ``min_s`` [s]."""
    out = np.zeros(mask.size, bool)
    for a, b in runs(mask):
        if t[b - 1] - t[a] > min_s:
            out[a:b] = True
    return out


def _seconds(t, mask) -> float:
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    return float(mask.sum()) * dt
