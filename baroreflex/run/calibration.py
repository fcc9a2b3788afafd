"""Per-recording calibration of H0 (intrinsic rate) and DeltaV (stroke volume).

From H alone, DeltaV trades against the level of P and P_sp and H0 against the P_sp baseline
(DESIGN.md, "identifiability"), and real resting heart rates sit at the saturated end of the
nominal baroreflex. Two documented ways through:

    "bp"    a pressure reference: the first ``window_s`` of a measured MAP, or a few cuff
            readings (t [s], P [mmHg]). H0 and DeltaV minimise the squared difference between
            the algebraic inverse's P and the reference at the reference times, plus a weak
            pull (1 per 10 bpm) of H0 towards the "rest" value below, which settles the
            direction in which a level-only reference cannot tell H0 from DeltaV. H0 is kept
            where the recording's 1st-99th percentile heart rates lie inside the reachable
            band [H0 - V_H/delta_H, H0 + beta_H/delta_H]: without that bound the fit prefers
            a saturated baroreflex (s at its bound, P proportional to H), which explains the
            level but not the physiology. When the recording's range is wider than the band
            (e.g. Valsalva strain), H0 is fixed at the centre and only DeltaV is fitted.
    "rest"  no reference: H0 such that the median heart rate of the first ``window_s`` sits at
            the centre of the baroreflex (s = 0.5 at steady state, so H0 = H_rest -
            Y(0.5) / delta_H, about H_rest + 7.2 bpm with nominal parameters); DeltaV stays
            nominal. Absolute P and P_sp levels then rest on that assumption.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from baroinv.baroreflex.data.recording import Recording
from baroinv.baroreflex.model.left_inverse import Y_of_s
from baroinv.baroreflex.model.parameters import Parameters
from baroinv.baroreflex.model.units import hz_to_bpm

MODES = ("none", "rest", "bp")
LEVELS_NOTE = ("absolute P and P_sp levels depend on H0 and DeltaV, which heart rate alone "
               "cannot fix")


@dataclass(frozen=True)
class Calibration:
    mode: str = "none"
    window_s: float = 60.0
    H0_bounds_bpm: tuple[float, float] = (40.0, 180.0)
    DeltaV_bounds_ml: tuple[float, float] = (5.0, 300.0)

    def __post_init__(self):
        if self.mode not in MODES:
            raise ValueError(f"calibration mode {self.mode!r} is not one of {', '.join(MODES)}")
        if not (np.isfinite(self.window_s) and self.window_s > 0):
            raise ValueError(f"calibration window {self.window_s!r} s must be a positive number")


def rest_H0_bpm(rec: Recording, p: Parameters, window_s: float) -> float:
    H_rest = float(np.median(rec.H[rec.t <= rec.t[0] + window_s]))
    return H_rest - hz_to_bpm(Y_of_s(0.5, p) / p.delta_H)


def reference_from_recording(rec: Recording, window_s: float):
    """The measured MAP of the first ``window_s`` as a reference (t, P)."""
    if rec.P is None:
        raise ValueError(f"{rec.name}: no measured pressure (column P) to calibrate with")
    m = rec.t <= rec.t[0] + window_s
    return rec.t[m], rec.P[m]


def calibrate(rec: Recording, p: Parameters, cal: Calibration, reference=None,
              preprocess=None) -> tuple[Parameters, dict]:
    """Calibrated parameters and a report. ``reference`` = (t, P) for mode "bp"."""
    if cal.mode == "none":
        return p, {"mode": "none", "note": LEVELS_NOTE}
    H0_rest = float(np.clip(rest_H0_bpm(rec, p, cal.window_s), *cal.H0_bounds_bpm))
    if cal.mode == "rest":
        q = p.with_(H0_bpm=H0_rest)
        return q, {"mode": "rest", "H0_bpm": H0_rest, "DeltaV": q.DeltaV,
                   "note": "H0 from the resting heart rate (s = 0.5); " + LEVELS_NOTE}
    from baroinv.baroreflex.estimators.algebraic import AlgebraicConfig, invert
    from baroinv.baroreflex.estimators.preprocess import filter_heart_rate
    from scipy.optimize import least_squares

    t_ref, P_ref = reference if reference is not None else reference_from_recording(
        rec, cal.window_s)
    f = filter_heart_rate(rec, preprocess or AlgebraicConfig().preprocess)
    cfg = AlgebraicConfig()
    end = float(np.max(t_ref)) + 30.0  # P only needs the start of the recording
    keep = f.t <= end

    def residual(theta):
        q = p.with_(H0_bpm=float(theta[0]), DeltaV=float(theta[1]))
        P = invert(f.t[keep], f.H[keep], f.dH[keep], q, cfg.margins)["P"]
        return np.r_[np.interp(t_ref, f.t[keep], P) - P_ref,
                     np.sqrt(len(t_ref)) * (theta[0] - H0_rest) / 10.0]

    H0_lo, H0_hi = band_H0_interval(rec, p)
    H0_lo, H0_hi = max(H0_lo, cal.H0_bounds_bpm[0]), min(H0_hi, cal.H0_bounds_bpm[1])
    fixed_H0 = H0_lo >= H0_hi
    if fixed_H0:
        H0_lo = H0_hi = 0.5 * (H0_lo + H0_hi)
    H0_start = float(np.clip(H0_rest, H0_lo, H0_hi))
    dv_lo, dv_hi = cal.DeltaV_bounds_ml
    if fixed_H0:
        sol = least_squares(lambda th: residual([H0_start, th[0]]), [p.DeltaV],
                            bounds=([dv_lo], [dv_hi]), x_scale=[20.0])
        theta = [H0_start, float(sol.x[0])]
    else:
        sol = least_squares(residual, [H0_start, float(np.clip(p.DeltaV, dv_lo, dv_hi))],
                            bounds=([H0_lo, dv_lo], [H0_hi + 1e-9, dv_hi]), x_scale=[10.0, 20.0])
        theta = [float(sol.x[0]), float(sol.x[1])]
    q = p.with_(H0_bpm=theta[0], DeltaV=theta[1])
    res = residual(theta)
    rms = float(np.sqrt(np.mean(res[:-1] ** 2)))
    cov = fit_covariance(sol.jac, res[:-1], fixed_H0)
    return q, {"mode": "bp", "H0_bpm": q.H0_bpm, "DeltaV": q.DeltaV, "reference_points":
               int(len(t_ref)), "reference_rms_mmHg": rms, "H0_rest_bpm": H0_rest,
               "H0_interval_bpm": [H0_lo, H0_hi], "H0_fixed_at_band_centre": bool(fixed_H0),
               "covariance_H0_DeltaV": cov.tolist()}


def fit_covariance(jac, residuals, fixed_H0: bool) -> np.ndarray:
    """Laplace covariance of (H0 [bpm], DeltaV [ml]) from the calibration fit:
    s^2 (J^T J)^-1 (n / n_eff) at the optimum, s^2 the residual variance [mmHg^2] over n - k
    degrees of freedom and J the fit's Jacobian (H0 pull row included). The reference
    residuals are autocorrelated (a continuous pressure trace), so the information of the n
    points is that of n_eff = n (1 - r) / (1 + r) independent ones, r their lag-1
    autocorrelation (AR(1)). A fixed H0 (band centre) has zero variance."""
    J = np.atleast_2d(np.asarray(jac, float))
    r = np.asarray(residuals, float)
    n, k = r.size, J.shape[1]
    rho = float(np.corrcoef(r[:-1], r[1:])[0, 1]) if n > 3 and np.std(r) > 0 else 0.0
    rho = min(max(rho, 0.0), 0.999)
    n_eff = max(n * (1 - rho) / (1 + rho), k + 1.0)
    s2 = float(np.sum(r**2)) / max(n - k, 1)
    cov = s2 * (n / n_eff) * np.linalg.pinv(J.T @ J)
    if fixed_H0:
        return np.array([[0.0, 0.0], [0.0, float(cov[0, 0])]])
    return cov


def band_H0_interval(rec: Recording, p: Parameters) -> tuple[float, float]:
    """H0 values [bpm] whose reachable band holds the 1st-99th percentile of rec.H."""
    lo_off, hi_off = p.H0_bpm - p.reachable_band_bpm()[0], p.reachable_band_bpm()[1] - p.H0_bpm
    h1, h99 = np.percentile(rec.H, [1, 99])
    return float(h99 - hi_off), float(h1 + lo_off)


def cuff_readings(rec: Recording, times_s, average_s: float = 10.0):
    """Cuff-like readings from a measured MAP: the mean over ``average_s`` around each time."""
    t = np.asarray(times_s, float)
    P = np.array([rec.P[np.abs(rec.t - ti) <= average_s / 2].mean() for ti in t])
    return t, P


def read_cuff_file(path):
    """A CSV with columns t [s] and P [mmHg] (cuff readings)."""
    from baroinv.baroreflex.data.recording import RecordingError

    try:
        data = np.genfromtxt(path, delimiter=",", names=True, dtype=float)
        t, P = np.atleast_1d(data["t"]), np.atleast_1d(data["P"])
    except (OSError, ValueError, KeyError) as err:
        raise RecordingError(path, f"cuff readings need columns t,P ({err})") from None
    if t.size < 1 or not (np.all(np.isfinite(t)) and np.all(np.isfinite(P))):
        raise RecordingError(path, "cuff readings must be finite numbers")
    return t, P
