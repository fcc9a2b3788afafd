"""Per-recording OCP solve: checks, warm start, (windowed) IPOPT solve, the Estimate.

    1. shared preprocessing (uniform grid, Hampel despike, Savitzky-Golay derivative);
    2. data admissibility: runs where the data leave C_LI / A_stab for longer than
       ``max_violation_s`` make the recording infeasible (status "failed", no estimate is
       written, and the message names the condition and the time ranges); shorter runs and
       despiked samples are artefacts, given zero data weight, and flagged;
    3. sigma, the noise level of H, estimated from the data when not given
       (:mod:`baroinv.baroreflex.estimators.noise`: blind to the physiological bands, sees beat
       quantisation);
    4. the prior mean of P_sp (:mod:`baroinv.inverse_ocp.prior`) and lambda chosen from the data
       unless given (:class:`baroinv.inverse_ocp.problem.Weighting`);
       warm start from the algebraic inverse; IPOPT with exact Hessian; long recordings in
       overlapping windows of one reused NLP;
    5. post-solve checks: IPOPT's status, and runs where the fit misses the data by more
       than 3 sigma for longer than ``max_violation_s`` (with the constraints active there).
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
from baroinv.baroreflex.data.recording import Recording
from baroinv.baroreflex.estimators.adaptive import adaptive_preprocess
from baroinv.baroreflex.estimators.algebraic import invert
from baroinv.baroreflex.estimators.finish import finish_estimate
from baroinv.baroreflex.estimators.noise import estimate_noise_bpm
from baroinv.baroreflex.estimators.preprocess import filter_heart_rate
from baroinv.baroreflex.estimators.result import (
    FLAG_DESPIKED,
    FLAG_OUTSIDE_A_STAB,
    FLAG_OUTSIDE_CLI,
    Estimate,
    failed_estimate,
)
from baroinv.baroreflex.model.left_inverse import D_range_on_curve, admissibility_of
from baroinv.baroreflex.model.parameters import Parameters
from baroinv.inverse_ocp.diagnostics import data_violations, misfit_runs
from baroinv.inverse_ocp.prior import prior_mean
from baroinv.inverse_ocp.problem import OCPConfig
from baroinv.inverse_ocp.transcription import transcription_for
from baroinv.inverse_ocp.uncertainty import BandAccumulator
from baroinv.inverse_ocp.windows import blend_weights, window_plan

METHOD = "ocp"


def _failed(t, method_msg, cfg, p, seconds, admissibility=None, extra=None) -> Estimate:
    return failed_estimate(t, method=METHOD, message=method_msg, params=p, config=cfg,
                           seconds=seconds, admissibility=admissibility, extra=extra)


def estimate(
    recording: Recording, params: Parameters | None = None, config: OCPConfig | None = None
) -> Estimate:
    """Reconstruct H, P and P_sp of ``recording`` by the inverse OCP."""
    p = params or Parameters()
    cfg = config or OCPConfig()
    start = time.perf_counter()
    pre, smoothing = adaptive_preprocess(recording, cfg.preprocess, cfg.weighting.window)
    f = filter_heart_rate(recording, pre)
    t, N = f.t, f.t.size
    dt = f.dt

    warm = invert(t, f.H, f.dH, p, cfg.margins)
    report = admissibility_of(t, f.H, warm["Y"], warm["s_raw"], p, cfg.margins).to_dict()

    d_lo, d_hi = D_range_on_curve(p, cfg.margins.eps_sat)
    if cfg.margins.eps_deg > d_hi:
        return _failed(t, f"A_stab is empty: eps_deg = {cfg.margins.eps_deg:g} exceeds the "
                       f"largest |D| = {d_hi:.3f} reachable with these parameters", cfg, p,
                       time.perf_counter() - start, report)

    violations = data_violations(t, f.H, warm["Y"], warm["s_raw"], p, cfg.margins)
    too_long = [v for v in violations if v.duration > cfg.acceptance.max_violation_s]
    if too_long:
        shown = "; ".join(v.describe() for v in too_long[:5])
        more = f" (and {len(too_long) - 5} more)" if len(too_long) > 5 else ""
        return _failed(t, f"data cannot be explained by the model: {shown}{more}", cfg, p,
                       time.perf_counter() - start, report,
                       {"violations": [v.__dict__ for v in too_long]})

    artefact = np.zeros(N, dtype=bool)
    for v in violations:
        artefact[v.start:v.stop] = True
    weights = np.where(artefact | f.despiked, 0.0, 1.0)
    sigma = cfg.weighting.noise_bpm or estimate_noise_bpm(f.H_measured, dt)
    mean, prior = prior_mean(t, f.H_despiked, f.H_measured, sigma, p, cfg.weighting.prior)
    lam, lam_tv = cfg.weights(pre.savgol_window_s,
                              None if mean is None else prior["rms_mmHg"])
    if cfg.problem.regularizer == "tv2+tv" and lam_tv == 0.0:
        # the same problem; without a weight the TV slacks would be free to grow
        cfg = replace(cfg, problem=replace(cfg.problem, regularizer="tv2"))

    # warm start inside the bounds: P >= P_min, s in A_stab
    P0 = warm["P"] if cfg.problem.P_min is None else np.maximum(warm["P"], cfg.problem.P_min)
    Psp0 = P0 - (warm["P"] - warm["Psp"])
    H0 = f.H * 60.0

    window, overlap = cfg.windows.samples(dt)
    plan = window_plan(N, window, overlap)
    size = plan[0][1] - plan[0][0]
    build_start = time.perf_counter()
    nlp, cached = transcription_for(size, cfg, p)
    build_seconds = time.perf_counter() - build_start

    keys = ("H_bpm", "P", "Psp", "s", "Y", "D")
    stitched = {k: np.zeros(N) for k in keys}
    iterations, statuses, obj = 0, [], {"data": 0.0, "reg": 0.0}
    active = {}
    band = BandAccumulator(nlp, cfg.band, N)
    for (a, b), w in zip(plan, blend_weights(plan, N), strict=True):
        m = None if mean is None else mean[a:b]
        x0 = nlp.initial_guess(H0[a:b], P0[a:b], Psp0[a:b], dt, m)
        sol = nlp.solve(f.H_despiked[a:b], weights[a:b], sigma, lam / sigma, dt, x0, m,
                        lam_tv / sigma)
        iterations += sol["iterations"]
        statuses.append(sol["return_status"])
        obj["data"] += sol["objective_data"]
        obj["reg"] += sol["objective_reg"]
        for k in keys:
            stitched[k][a:b] += w * sol[k]
        band.add(nlp, sol, a, b, w, f.H_despiked[a:b], weights[a:b], sigma, lam / sigma, dt,
                 lam_tv / sigma)
        for k, v in nlp.active_fractions(sol).items():
            active[k] = active.get(k, 0.0) + v * (b - a) / sum(y - x for x, y in plan)
        if not sol["success"]:
            break
    seconds = time.perf_counter() - start
    extra = {"noise_bpm": sigma, "noise_estimated": cfg.weighting.noise_bpm is None,
             "lam": lam, "lam_chosen_from_data": cfg.weighting.lam is None,
             "regularizer": cfg.problem.regularizer, "lam_tv": lam_tv,
             "prior_mean": prior,
             "smoothing": smoothing,
             "build_seconds": build_seconds, "nlp_cached": cached, "windows": len(plan),
             "window_samples": size,
             "overlap_samples": plan[0][1] - plan[1][0] if len(plan) > 1 else 0,
             "ipopt_status": statuses, "objective": obj, "active_constraints": active,
             "artefact_samples": int(artefact.sum()), "despiked_samples": int(f.despiked.sum())}

    failed = [s for s in statuses if s not in ("Solve_Succeeded", "Solved_To_Acceptable_Level")]
    if failed:
        return _failed(t, f"IPOPT did not converge: {failed[0]} (window {len(statuses)} of "
                       f"{len(plan)}; active constraints: {_active_text(active)})", cfg, p,
                       seconds, report, extra)

    residual = np.where(weights > 0, (stitched["H_bpm"] - f.H_despiked) / sigma, 0.0)
    misfits = [(a, b, rms) for a, b, rms in misfit_runs(t, residual, cfg.acceptance.misfit_window_s,
                                                         max(cfg.acceptance.misfit_sigmas,
                                                             cfg.acceptance.misfit_min_bpm / sigma))
               if t[b - 1] - t[a] > cfg.acceptance.max_violation_s]
    if misfits:
        a, b, rms = max(misfits, key=lambda m: m[1] - m[0])
        message = (f"the model cannot follow the data during {t[a]:.1f}-{t[b - 1]:.1f} s "
                   f"(running RMS of the H residual {rms:.1f} sigma, sigma = {sigma:.2f} bpm); "
                   f"active constraints: {_active_text(active)}")
        return _failed(t, message, cfg, p, seconds, report, extra)

    flags = (np.where(artefact, FLAG_OUTSIDE_CLI | FLAG_OUTSIDE_A_STAB, 0)
             | np.where(f.despiked, FLAG_DESPIKED, 0))
    n_art, n_spk = int(artefact.sum()), int(f.despiked.sum())
    message = f"IPOPT {statuses[-1]} in {iterations} iterations"
    if n_spk:
        message += f"; {n_spk} despiked samples given zero weight"
    if n_art:
        message += (f"; runs under {cfg.acceptance.max_violation_s:g} s outside C_LI/A_stab "
                    "treated as artefacts")
    # C_LI and A_stab hold by construction at the collocation points: flags come from the data
    est = finish_estimate(
        recording, method=METHOD, t=t, H=stitched["H_bpm"], P=stitched["P"],
        Psp=stitched["Psp"], s=stitched["s"], Y=stitched["Y"], params=p, margins=cfg.margins,
        config=cfg, seconds=seconds, message=message, flags=flags, admissibility=report,
        check_admissibility=False, iterations=iterations, extra=extra,
        P_min=cfg.problem.P_min)
    band.attach(est, recording, cfg.problem.P_min)
    est.seconds = time.perf_counter() - start
    return est


def _active_text(active: dict) -> str:
    on = [f"{k} {100 * v:.0f} %" for k, v in active.items() if v > 0.005]
    return ", ".join(on) if on else "none"
