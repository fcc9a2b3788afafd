"""Sliding-mode observer baseline (paper section IX.B).

P_sp is an augmented, slowly varying state; the measured heart rate drives all three states
through a saturated sign of the output error e = H - H_hat [bpm]:

    dH_hat/dt   = f_H(H_hat, P_hat, Psp_hat) + k_H   sat(e / phi) / 60     [s^-2]
    dP_hat/dt   = f_P(H_hat, P_hat, Psp_hat) + k_P   sat(e / phi)          [mmHg/s]
    dPsp_hat/dt =                              k_Psp sat(e / phi)          [mmHg/s]

sat(x) = clip(x, -1, 1) is the sign function smoothed by a boundary layer of width phi [bpm]
(the usual remedy against chattering; with phi small it is the discontinuous sign).
k_H is in bpm/s. Integration: explicit Euler at ``substeps`` steps per sample with the
measurement interpolated linearly; the observer starts at the equilibrium of the first
filtered heart rate (P_sp = the nominal 100 mmHg, then pulled by the injection).

Gains are calibrated jointly over all recordings by ``scipy.optimize.differential_evolution``
(bounded, vectorised over the population), minimising the mean NRMSE of H_hat: one
parameterisation for every recording, as in the paper.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field

import numpy as np
from baroinv.baroreflex.data.atomic import write_text_atomic
from baroinv.baroreflex.data.recording import Recording
from baroinv.baroreflex.estimators.finish import finish_estimate
from baroinv.baroreflex.estimators.preprocess import resample_uniform
from baroinv.baroreflex.estimators.result import Estimate
from baroinv.baroreflex.model.equations import baroreflex_activation, rates
from baroinv.baroreflex.model.left_inverse import Margins, Y_of
from baroinv.baroreflex.model.parameters import Parameters
from baroinv.baroreflex.model.units import SECONDS_PER_MINUTE, bpm_to_hz, hz_to_bpm

METHOD = "smo"
BOUNDS = {"k_H": (0.0, 10.0), "k_P": (-20.0, 20.0), "k_Psp": (0.0, 20.0),
          "phi_bpm": (0.5, 10.0)}


@dataclass(frozen=True)
class SMOGains:
    k_H: float = 2.0
    k_P: float = 0.0
    k_Psp: float = 2.0
    phi_bpm: float = 2.0
    substeps: int = 4

    def to_dict(self) -> dict:
        return asdict(self)


def save_gains(path, gains: SMOGains, info: dict) -> None:
    write_text_atomic(path, json.dumps({"gains": gains.to_dict(), **info}, indent=2) + "\n")


def load_gains(path) -> SMOGains:
    from baroinv.baroreflex.config import ConfigError

    try:
        data = json.loads(open(path, encoding="utf-8").read())
        return SMOGains(**data["gains"])
    except (OSError, ValueError, KeyError, TypeError) as err:
        raise ConfigError(f"{path}: not a gains file written by smo-calibrate ({err})") \
            from None


def run_observer(t, H_meas_bpm, gains_matrix, p: Parameters, substeps: int = 4):
    """Integrate the observer for many gain vectors at once.

    H_meas_bpm: (R, N) recordings on a common uniform grid ``t`` (NaN-padded at the end);
    gains_matrix: (G, 4) rows (k_H, k_P, k_Psp, phi). Returns H_hat, P_hat, Psp_hat of shape
    (G, R, N).
    """
    G = gains_matrix.shape[0]
    R, N = H_meas_bpm.shape
    kH, kP, kU, phi = (gains_matrix[:, i][:, None] for i in range(4))
    from baroinv.baroreflex.model.equations import equilibrium

    H0 = np.nan_to_num(H_meas_bpm[:, 0], nan=75.0)
    Heq, Peq = equilibrium(100.0, p)
    H = np.broadcast_to(bpm_to_hz(H0), (G, R)).copy()
    P = np.broadcast_to(Peq * H0 / hz_to_bpm(Heq), (G, R)).copy()
    U = np.full((G, R), 100.0)
    out = np.empty((3, G, R, N))
    dt = float(t[1] - t[0]) / substeps
    Hm = np.nan_to_num(H_meas_bpm, nan=0.0)
    valid = np.isfinite(H_meas_bpm)
    for k in range(N):
        out[0, :, :, k], out[1, :, :, k], out[2, :, :, k] = hz_to_bpm(H), P, U
        if k == N - 1:
            break
        for j in range(substeps):
            w = j / substeps
            y = (1 - w) * Hm[:, k] + w * Hm[:, k + 1]
            v = np.clip((y - hz_to_bpm(H)) / phi, -1.0, 1.0) * (valid[:, k + 1])
            fH, fP = rates(H, P, U, p)
            H = H + dt * (fH + bpm_to_hz(kH * v))
            P = P + dt * (fP + kP * v)
            U = U + dt * kU * v
    return out[0], out[1], out[2]


def _grid(recordings):
    fs = recordings[0].sampling_rate
    recs = [resample_uniform(r, fs)[0] for r in recordings]
    N = max(len(r) for r in recs)
    t = np.arange(N) / fs
    Hm = np.full((len(recs), N), np.nan)
    for i, r in enumerate(recs):
        Hm[i, :len(r)] = r.H
    return t, Hm


def calibrate_gains(recordings, params: Parameters | None = None, maxiter: int = 30,
                    popsize: int = 12, seed: int = 0, progress=None) -> tuple[SMOGains, dict]:
    """Joint gains for all ``recordings`` (mean NRMSE of H_hat), bounded global search."""
    from scipy.optimize import differential_evolution

    p = params or Parameters()
    t, Hm = _grid(recordings)
    span = np.nanmax(Hm, axis=1) - np.nanmin(Hm, axis=1)
    start = time.perf_counter()

    def objective(X):  # X: (4, S) in vectorised mode
        Hh, _, _ = run_observer(t, Hm, X.T, p)
        err = np.sqrt(np.nanmean((Hh - Hm[None]) ** 2, axis=2)) / span[None]
        return np.nan_to_num(err.mean(axis=1), nan=1e6)

    gen = [0]

    def callback(*_args, **_kw):
        gen[0] += 1
        if progress is not None:
            progress(gen[0], maxiter)

    res = differential_evolution(objective, list(BOUNDS.values()), maxiter=maxiter,
                                 popsize=popsize, seed=seed, vectorized=True,
                                 updating="deferred", polish=False, callback=callback, tol=1e-6)
    gains = SMOGains(*map(float, res.x))
    info = {"objective_mean_H_nrmse": float(res.fun), "recordings": [r.name for r in recordings],
            "bounds": BOUNDS, "generations": int(res.nit), "seconds": time.perf_counter() - start}
    return gains, info


def estimate(recording: Recording, params: Parameters | None = None, config=None) -> Estimate:
    """Run the observer with ``config`` (SMOConfig: a gains file and the margins; or SMOGains)."""
    p = params or Parameters()
    gains = config.gains() if hasattr(config, "gains") else (config or SMOGains())
    margins = getattr(config, "margins", Margins())
    start = time.perf_counter()
    rec, _ = resample_uniform(recording)
    G = np.array([[gains.k_H, gains.k_P, gains.k_Psp, gains.phi_bpm]])
    Hh, Ph, Uh = (x[0, 0] for x in run_observer(rec.t - rec.t[0], rec.H[None], G, p,
                                                 gains.substeps))
    seconds = time.perf_counter() - start
    H_hz = bpm_to_hz(Hh)
    return finish_estimate(recording, method=METHOD, t=rec.t, H=Hh, P=Ph, Psp=Uh,
                           s=baroreflex_activation(Ph, Uh, p),
                           Y=Y_of(H_hz, np.gradient(H_hz, rec.t), p), params=p,
                           margins=margins, config=config or gains, seconds=seconds,
                           message="sliding-mode observer", extra={"gains": gains.to_dict()})


@dataclass(frozen=True)
class SMOConfig:
    """For ``solve --method smo``: a gains file from ``smo-calibrate`` (defaults otherwise)."""

    gains_file: str = ""
    margins: Margins = field(default_factory=Margins)

    def gains(self) -> SMOGains:
        return load_gains(self.gains_file) if self.gains_file else SMOGains()

    def to_dict(self) -> dict:
        return asdict(self)


def physiology_report(est: Estimate, truth_Psp=None) -> dict:
    """How physiological the P_sp estimate is: range, excursions, total variation."""
    minutes = (est.t[-1] - est.t[0]) / SECONDS_PER_MINUTE
    out = {"frac_Psp_outside_40_200": float(np.mean((est.Psp < 40) | (est.Psp > 200))),
           "Psp_min": float(est.Psp.min()), "Psp_max": float(est.Psp.max()),
           "Psp_total_variation_per_min": float(np.abs(np.diff(est.Psp)).sum() / minutes)}
    if truth_Psp is not None:
        tv_true = np.abs(np.diff(np.interp(est.t, est.t, truth_Psp))).sum() / minutes
        out["true_total_variation_per_min"] = float(tv_true)
    return out
