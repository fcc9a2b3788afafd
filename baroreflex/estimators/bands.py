"""Credible bands of an estimate: the summary written to ``<name>.json`` under ``band``.

Every method that computes a band puts the arrays P_lo, P_hi, Psp_lo, Psp_hi [mmHg] in
``Estimate.bands`` (:data:`baroinv.baroreflex.estimators.result.BAND_COLUMNS`) and the
summary of :func:`band_summary` in ``Estimate.extra["band"]``: level, method, mean and
median width of each band [mmHg] over the scored samples and, when the recording carries
the truth, the empirical coverage (fraction of scored samples whose true value lies inside
the band).
"""

from __future__ import annotations

import numpy as np
from baroinv.baroreflex.estimators.metrics import scored_mask

#: what a band covers when the model parameters are nominal (no blood-pressure calibration)
NOISE_ONLY_NOTE = ("levels rest on nominal parameters (H0, DeltaV not calibrated): the band "
                   "covers the measurement noise only, not the uncertainty of the levels")


def coverage(t, truth, lo, hi, flags=None, metrics_config=None) -> float:
    """Fraction of the scored samples (:func:`baroinv.baroreflex.estimators.metrics.scored_mask`)
    with
    lo <= truth <= hi; truth on the grid t."""
    m = scored_mask(t, metrics_config, flags) & np.isfinite(truth)
    if not m.any():
        return float("nan")
    x = np.asarray(truth, float)[m]
    return float(np.mean((np.asarray(lo)[m] <= x) & (x <= np.asarray(hi)[m])))


def band_summary(est, recording=None, *, level: float, method: str, metrics_config=None,
                 **details) -> dict:
    """The ``extra["band"]`` entry of ``est`` (see the module docstring); ``details`` are
    method-specific facts added as they are (e.g. the Hessian used, a calibration scale)."""
    m = scored_mask(est.t, metrics_config, est.flags)
    out = {"level": float(level), "method": method}
    for name in ("P", "Psp"):
        lo, hi = est.bands.get(f"{name}_lo"), est.bands.get(f"{name}_hi")
        if lo is None or hi is None:
            continue
        width = (np.asarray(hi) - np.asarray(lo))[m]
        out[f"{name}_mean_width_mmHg"] = float(np.mean(width))
        out[f"{name}_median_width_mmHg"] = float(np.median(width))
        truth = getattr(recording, name, None) if recording is not None else None
        if truth is not None:
            on_grid = np.interp(est.t, recording.t, truth)
            out[f"{name}_coverage"] = coverage(est.t, on_grid, lo, hi, est.flags,
                                               metrics_config)
    out.update(details)
    return out


def level_sensitivities(est, params) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(dP/dH0, dP_sp/dH0 [mmHg per bpm], dP/dDeltaV, dP_sp/dDeltaV [mmHg per ml]) along
    the estimate, by linearising the model around it.

    DeltaV: exact (DESIGN.md: DeltaV -> c DeltaV maps P -> c P, P_sp -> P_sp + (c - 1) P with
    H unchanged), so both derivatives are P / DeltaV. H0: it shifts Y = dH/dt - delta_H (H0 - H)
    by -delta_H dH0, so the root s of Q(s, Y) = 0 moves by ds = (gamma s + 1) delta_H dH0 / D;
    P follows the linearised pressure equation d(dP)/dt = -a(s) dP - a'(s) ds P (started, and
    restarted after each gap, at its quasi-steady value) and dP_sp = dP - ds / (alpha_sp s (1-s)).
    """
    from baroinv.baroreflex.data.recording import gap_starts

    p = params
    t, P, s, D = (np.asarray(v, float) for v in (est.t, est.P, est.s, est.D))
    RC = p.R_a * p.C_a
    a = 1.0 / (RC * (1.0 + p.alpha * (1.0 - s)))
    da = p.alpha * RC * a**2
    ds = (p.gamma * s + 1.0) * p.delta_H / 60.0 / D  # per bpm of H0
    forcing = -da * ds * P
    dP = np.empty_like(P)
    restart = np.zeros(t.size, bool)
    restart[0] = True
    restart[gap_starts(t) + 1] = True
    for k in range(t.size):
        if restart[k]:
            dP[k] = forcing[k] / a[k]
            continue
        h = t[k] - t[k - 1]
        decay = np.exp(-a[k] * h)  # exact step for frozen coefficients
        dP[k] = decay * dP[k - 1] + (1.0 - decay) * forcing[k] / a[k]
    dPsp = dP - ds / (p.alpha_sp * s * (1.0 - s))
    return dP, dPsp, P / p.DeltaV, P / p.DeltaV


def add_parameter_uncertainty(est, params, cal_info: dict | None, recording=None) -> None:
    """Widen ``est``'s band by the uncertainty of the calibrated H0 and DeltaV (their Laplace
    covariance from the calibration fit, propagated linearly by :func:`level_sensitivities`),
    or say in ``extra["band"]`` that the band covers the noise only."""
    if not est.bands or "band" not in est.extra:
        return
    band = est.extra["band"]
    cov = (cal_info or {}).get("covariance_H0_DeltaV")
    if cov is None:
        mode = (cal_info or {}).get("mode", "none")
        band["covers"] = "noise"
        band["note"] = (NOISE_ONLY_NOTE if mode == "none" else
                        f"calibration {mode!r} gives no covariance of H0/DeltaV: the band "
                        "covers the measurement noise only, not the uncertainty of the levels")
        return
    from scipy.stats import norm

    C = np.asarray(cov, float)
    dP_H0, dPsp_H0, dP_DV, dPsp_DV = level_sensitivities(est, params)
    z = float(norm.ppf(0.5 + band["level"] / 2.0))
    for name, g0, g1 in (("P", dP_H0, dP_DV), ("Psp", dPsp_H0, dPsp_DV)):
        var = C[0, 0] * g0**2 + 2 * C[0, 1] * g0 * g1 + C[1, 1] * g1**2
        value = getattr(est, name)
        lo, hi = est.bands[f"{name}_lo"], est.bands[f"{name}_hi"]
        half_lo = np.sqrt((value - lo) ** 2 + z**2 * var)
        half_hi = np.sqrt((hi - value) ** 2 + z**2 * var)
        est.bands[f"{name}_lo"], est.bands[f"{name}_hi"] = value - half_lo, value + half_hi
        band[f"{name}_parameter_sd_mean_mmHg"] = float(np.mean(np.sqrt(var)))
    band["covers"] = "noise and the calibrated H0, DeltaV (linearised)"
    band["sd_H0_bpm"] = float(np.sqrt(C[0, 0]))
    band["sd_DeltaV_ml"] = float(np.sqrt(C[1, 1]))
    again = band_summary(est, recording, level=band["level"], method=band["method"])
    band.update({k: v for k, v in again.items() if "width" in k or "coverage" in k})
