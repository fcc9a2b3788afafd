"""Stability analysis of the inverse (paper sections V and VII) and an empirical check.

    sweep        C_H on eps_sat x eps_deg (log-spaced), empty A_stab cells left empty
    sensitivity  Spearman correlation of log C_H with the fixed bounds U, M_Ydot, M_sdot, T
    monte_carlo  median and 5/25/75/95 % envelopes of C_H along eps_sat and along eps_deg,
                 sampling the most sensitive uncertain bounds
    empirical    pairs of admissible simulated trajectories (perturbed input, same initial
                 state): measured ||u1-u2|| / ||H1-H2||_{W2} against C_H at the margins and
                 bounds the pair satisfies; also the amplification of the inverse the project
                 uses, ||u1-u2|| / ||H1-H2||_{W1} (it needs H and dH/dt only)
    operating    the C_H-minimising margins that still admit 99 % of the samples of the
                 simulated dataset

Run through ``baroinv stability --out DIR``.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from baroinv.baroreflex.data.atomic import atomic_path
from baroinv.baroreflex.data.synthetic import SyntheticConfig, draw_envelope, envelope
from baroinv.baroreflex.model.equations import baroreflex_activation, pressure_decay_rate, rates
from baroinv.baroreflex.model.left_inverse import D as D_of
from baroinv.baroreflex.model.left_inverse import Y_of
from baroinv.baroreflex.model.parameters import Parameters
from baroinv.baroreflex.model.simulate import simulate
from baroinv.baroreflex.model.stability import (
    REFERENCE_MARGINS,
    AStabGrid,
    Bounds,
    EmptyAStab,
    stability_constant,
    sweep,
)
from scipy.stats import spearmanr


@dataclass(frozen=True)
class StudyConfig:
    n_eps_sat: int = 40
    n_eps_deg: int = 40
    eps_sat_range: tuple[float, float] = (1e-3, 0.49)
    eps_deg_range: tuple[float, float] = (1e-3, 10.0)
    n_sensitivity: int = 400
    n_monte_carlo: int = 300
    n_pairs: int = 1000
    seed: int = 0
    bounds: Bounds = Bounds()

    def __post_init__(self):
        for name in ("n_eps_sat", "n_eps_deg"):
            if getattr(self, name) < 2:
                raise ValueError(f"{name} must be >= 2 (grid points), got {getattr(self, name)}")
        for name in ("n_sensitivity", "n_monte_carlo", "n_pairs"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        (a, b), (c, d) = self.eps_sat_range, self.eps_deg_range
        if not (0 < a < b < 0.5):
            raise ValueError(f"eps_sat_range must satisfy 0 < lo < hi < 0.5, got ({a}, {b})")
        if not (0 < c < d):
            raise ValueError(f"eps_deg_range must satisfy 0 < lo < hi, got ({c}, {d})")


def grid_axes(cfg: StudyConfig):
    es = np.logspace(*np.log10(cfg.eps_sat_range), cfg.n_eps_sat)
    ed = np.logspace(*np.log10(cfg.eps_deg_range), cfg.n_eps_deg)
    return es, ed


def write_grid_csv(path, es, ed, C):
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(["eps_sat", "eps_deg", "C_H"])
        for i, a in enumerate(es):
            for j, b in enumerate(ed):
                w.writerow([f"{a:.6g}", f"{b:.6g}", "" if np.isnan(C[i, j]) else f"{C[i, j]:.6g}"])


# ------------------------------------------------------------------ sensitivity, MC

BOUND_RANGES = {  # log-uniform sampling ranges around the defaults
    "U": (100.0, 200.0),
    "M_Ydot": (0.05, 5.0),
    "M_sdot": (0.005, 0.5),
    "T": (2.0, 32.0),
}


def _sample_bounds(rng, names, n, base: Bounds):
    draws = []
    for _ in range(n):
        kw = {k: float(np.exp(rng.uniform(*np.log(BOUND_RANGES[k])))) for k in names}
        draws.append(replace(base, **kw))
    return draws


def sensitivity(grid, cfg: StudyConfig, points) -> list[dict]:
    """Spearman rho of log10 C_H with each bound, at several (eps_sat, eps_deg)."""
    rng = np.random.default_rng(cfg.seed)
    names = list(BOUND_RANGES)
    draws = _sample_bounds(rng, names, cfg.n_sensitivity, cfg.bounds)
    rows = []
    for es, ed in points:
        logc = np.log10([stability_constant(grid, es, ed, b) for b in draws])
        row = {"eps_sat": es, "eps_deg": ed}
        for k in names:
            row[k] = float(spearmanr([getattr(b, k) for b in draws], logc).statistic)
        rows.append(row)
    return rows


def monte_carlo(grid, cfg: StudyConfig, names, es_line, ed_line, es_fixed, ed_fixed) -> dict:
    """Percentiles of C_H along eps_sat (eps_deg fixed) and along eps_deg (eps_sat fixed)."""
    rng = np.random.default_rng(cfg.seed + 1)
    draws = _sample_bounds(rng, names, cfg.n_monte_carlo, cfg.bounds)
    q = [5, 25, 50, 75, 95]

    def along(pairs):
        out = np.full((len(pairs), len(q)), np.nan)
        for i, (es, ed) in enumerate(pairs):
            if grid.is_empty(es, ed):
                continue
            vals = [stability_constant(grid, es, ed, b) for b in draws]
            out[i] = np.percentile(vals, q)
        return out

    return {
        "percentiles": q,
        "eps_sat": es_line, "along_eps_sat": along([(e, ed_fixed) for e in es_line]),
        "eps_deg": ed_line, "along_eps_deg": along([(es_fixed, e) for e in ed_line]),
        "eps_deg_fixed": ed_fixed, "eps_sat_fixed": es_fixed, "sampled": names,
    }


# ------------------------------------------------------------------ trajectories


def reference_trajectories(p: Parameters, n: int = 50, seed: int = 0, duration: float = 1000.0):
    """Noise-free synthetic trajectories on the 5 ms grid (batched), with s, Y, dY, ds."""
    cfg = SyntheticConfig(duration_s=duration)
    t = np.arange(0.0, duration + 1e-9, cfg.dt_sim_s)
    U = np.stack([envelope(t, draw_envelope(np.random.default_rng([seed, i]), cfg))
                  for i in range(n)])
    tr = simulate(t, U, p, keep_every=4)  # 50 Hz is plenty for the maxima
    return trajectory_quantities(tr.t, tr.H, tr.P, tr.Psp, p)


def trajectory_quantities(t, H, P, Psp, p: Parameters) -> dict:
    """s, Y, D and the time derivatives of a model trajectory (exact dH; chain rule)."""
    dH, dP = rates(H, P, Psp, p)
    dPsp = np.gradient(Psp, t, axis=-1)
    s = baroreflex_activation(P, Psp, p)
    ds = p.alpha_sp * s * (1 - s) * (dP - dPsp)
    ddrive = -p.beta_H * (1 + p.gamma) / (1 + p.gamma * s) ** 2 - p.V_H
    d2H = ddrive * ds - p.delta_H * dH
    Y = Y_of(H, dH, p)
    return {"t": t, "H": H, "dH": dH, "d2H": d2H, "P": P, "Psp": Psp, "s": s, "ds": ds,
            "Y": Y, "dY": d2H + p.delta_H * dH, "D": D_of(s, Y, p)}


def derive_bounds(p: Parameters, n: int = 50, duration: float = 1000.0) -> dict:
    """Maxima of |u|, |dY/dt|, |ds/dt| and the margin quantiles over the simulated dataset."""
    q = reference_trajectories(p, n, duration=duration)
    margin = np.minimum(q["s"], 1 - q["s"])
    return {
        "U": float(np.abs(q["Psp"]).max()),
        "M_Ydot": float(np.abs(q["dY"]).max()),
        "M_sdot": float(np.abs(q["ds"]).max()),
        "s_margin_p1": float(np.percentile(margin, 1)),
        "D_p1": float(np.percentile(np.abs(q["D"]), 1)),
        "n_recordings": n,
    }


def empirical_pairs(grid, cfg: StudyConfig, p: Parameters) -> list[dict]:
    """Measured amplification against C_H for ``n_pairs`` admissible trajectory pairs."""
    rng = np.random.default_rng(cfg.seed + 2)
    T = cfg.bounds.T
    t = np.arange(0.0, T + 1e-9, 0.005)
    n = cfg.n_pairs
    base = (rng.uniform(80, 120, n)[:, None]
            + rng.uniform(2, 20, n)[:, None]
            * np.sin(2 * np.pi * t[None] / rng.uniform(4, 40, n)[:, None]
                     + rng.uniform(0, 2 * np.pi, n)[:, None]))
    ramp = np.clip(t / rng.uniform(0.5, 4, n)[:, None], 0, 1) ** 3  # delta(0) = 0, smooth
    amp = 10 ** rng.uniform(-2, 1, n)[:, None]  # 0.01 .. 10 mmHg
    pert = amp * ramp * np.sin(2 * np.pi * t[None] / rng.uniform(1, 20, n)[:, None])
    P0 = base[:, 0] + rng.uniform(-15, 15, n)
    s0 = baroreflex_activation(P0, base[:, 0], p)
    H0 = pressure_decay_rate(s0, p) * P0 / p.b  # P starts at its own steady state
    both = simulate(t, np.vstack([base, base + pert]), p, x0=(np.r_[H0, H0], np.r_[P0, P0]))
    q2 = trajectory_quantities(t, both.H[:n], both.P[:n], both.Psp[:n], p)
    q1 = trajectory_quantities(t, both.H[n:], both.P[n:], both.Psp[n:], p)
    rows = []
    for i in range(n):
        margin = min(np.minimum(q1["s"][i], 1 - q1["s"][i]).min(),
                     np.minimum(q2["s"][i], 1 - q2["s"][i]).min())
        eps_deg = min(np.abs(q1["D"][i]).min(), np.abs(q2["D"][i]).min())
        b = Bounds(U=float(np.abs(q2["Psp"][i]).max()), M_Ydot=float(np.abs(q2["dY"][i]).max()),
                   M_sdot=float(np.abs(q2["ds"][i]).max()), T=T)
        du = np.abs(q1["Psp"][i] - q2["Psp"][i]).max()
        w1 = (np.abs(q1["H"][i] - q2["H"][i]).max() + np.abs(q1["dH"][i] - q2["dH"][i]).max())
        w2 = w1 + np.abs(q1["d2H"][i] - q2["d2H"][i]).max()
        try:
            bound = stability_constant(grid, max(margin, 1e-6), eps_deg, b)
        except EmptyAStab:
            continue
        rows.append({"bound": bound, "actual": du / w2, "actual_W1": du / w1,
                     "eps_sat": margin, "eps_deg": eps_deg, "du_inf": du, "dH_W2": w2,
                     "U": b.U, "M_Ydot": b.M_Ydot, "M_sdot": b.M_sdot, "T": T})
    return rows


def operating_point(grid, es, ed, C, reference: dict) -> dict:
    """C_H-minimising grid cell whose margins admit 99 % of the simulated samples."""
    ok = (es[:, None] <= reference["s_margin_p1"]) & (ed[None, :] <= reference["D_p1"])
    Cm = np.where(ok & np.isfinite(C), C, np.inf)
    i, j = np.unravel_index(np.argmin(Cm), Cm.shape)
    return {"eps_sat": float(es[i]), "eps_deg": float(ed[j]), "C_H": float(C[i, j]),
            "log10_C_H": float(np.log10(C[i, j]))}


def write_rows_csv(path, rows: list[dict]):
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]), lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({k: f"{v:.6g}" if isinstance(v, float) else v for k, v in r.items()})


def run(outdir, cfg: StudyConfig, p: Parameters, progress=print,
        derive: bool = False) -> dict:
    """The whole study: CSVs and PNGs in ``outdir``; returns the summary."""
    from baroinv.comparisons.studies import stability_figures as figs

    out = Path(outdir)
    out.mkdir(parents=True, exist_ok=True)
    grid = AStabGrid(p)
    es, ed = grid_axes(cfg)
    progress(f"sweep {len(es)} x {len(ed)} (eps_sat x eps_deg)")
    C = sweep(grid, es, ed, cfg.bounds)
    write_grid_csv(out / "ch_grid.csv", es, ed, C)
    figs.surface(out / "ch_surface.png", es, ed, C)

    if derive:
        progress("deriving the reference bounds from 50 simulated recordings (about a minute)")
        ref = derive_bounds(p)
    else:
        ref = {**REFERENCE_MARGINS, "source": "stored (baroinv stability --derive-bounds)"}
    op = operating_point(grid, es, ed, C, ref)
    progress("correlation-based sensitivity")
    pts = [(0.01, 0.1), (0.1, 1.0), (op["eps_sat"], op["eps_deg"])]
    sens = sensitivity(grid, cfg, pts)
    write_rows_csv(out / "sensitivity.csv", sens)
    uncertain = sorted(("U", "M_Ydot", "M_sdot"),
                       key=lambda k: -abs(np.mean([r[k] for r in sens])))[:2]
    progress(f"Monte Carlo over {', '.join(uncertain)}")
    mc = monte_carlo(grid, cfg, uncertain, es[::2], ed[::2], op["eps_sat"], op["eps_deg"])
    figs.envelopes(out / "ch_uncertainty.png", mc)
    progress(f"empirical check on {cfg.n_pairs} trajectory pairs")
    pairs = empirical_pairs(grid, cfg, p)
    write_rows_csv(out / "empirical.csv", pairs)
    figs.empirical(out / "empirical.png", pairs)

    finite = C[np.isfinite(C)]
    i, j = np.unravel_index(np.nanargmin(C), C.shape)
    ratios = np.array([r["bound"] / r["actual"] for r in pairs])
    summary = {
        "grid_min": {"eps_sat": float(es[i]), "eps_deg": float(ed[j]), "C_H": float(C[i, j]),
                     "log10_C_H": float(np.log10(C[i, j]))},
        "grid_max_log10": float(np.log10(finite.max())),
        "empty_cells": int(np.isnan(C).sum()), "cells": int(C.size),
        "monotone_decreasing_in_eps_deg": _monotone(C, axis=1),
        "monotone_decreasing_in_eps_sat": _monotone(C, axis=0),
        "reference": ref, "operating_point": op, "bounds": cfg.bounds.to_dict(),
        "sensitivity": sens, "monte_carlo_sampled": uncertain,
        "empirical": {
            "pairs": len(pairs),
            "violations": int(sum(r["actual"] > r["bound"] for r in pairs)),
            "median_bound_over_actual": float(np.median(ratios)),
            "min_bound_over_actual": float(ratios.min()),
            "median_actual_W2": float(np.median([r["actual"] for r in pairs])),
            "median_actual_W1": float(np.median([r["actual_W1"] for r in pairs])),
            "p95_actual_W1": float(np.percentile([r["actual_W1"] for r in pairs], 95)),
        },
        "normalised_time_check": {
            "T_normalised": 40 / 7500,
            "log10_C_H_min": float(np.log10(C[i, j] * (40 / 7500) / cfg.bounds.T)),
        },
    }
    return summary


def _monotone(C, axis) -> bool:
    d = np.diff(C, axis=axis)
    return bool(np.all(d[np.isfinite(d)] <= 1e-9 * np.nanmax(C)))


def summary_text(s: dict) -> str:
    """The study's summary (``summary.json``) as the lines ``baroinv stability`` prints."""
    g, op, e, b = s["grid_min"], s["operating_point"], s["empirical"], s["bounds"]
    bT = Parameters.from_dict(s["params"]).b * b["T"]
    sens = "; ".join(
        f"({r['eps_sat']:.3g}, {r['eps_deg']:.3g}): "
        + ", ".join(f"{k} {r[k]:+.2f}" for k in ("U", "M_Ydot", "M_sdot", "T"))
        for r in s["sensitivity"])
    return "\n".join([
        f"C_H with U = {b['U']:g} mmHg, M_Ydot = {b['M_Ydot']:g} s^-3, M_sdot = "
        f"{b['M_sdot']:g} s^-1, T = {b['T']:g} s (model units: H in s^-1)",
        f"  decreasing in eps_deg: {s['monotone_decreasing_in_eps_deg']}, in eps_sat towards "
        f"0.5: {s['monotone_decreasing_in_eps_sat']}",
        f"  minimum over the feasible grid: log10 C_H = {g['log10_C_H']:.3f} at eps_sat = "
        f"{g['eps_sat']:.3g}, eps_deg = {g['eps_deg']:.3g}; maximum log10 C_H = "
        f"{s['grid_max_log10']:.2f}",
        f"  A_stab empty in {s['empty_cells']} of {s['cells']} cells (eps_deg above max |D|)",
        f"  |b| T alone = {bT:.0f}: log10 C_H >= {np.log10(bT):.2f} "
        "everywhere; the paper's -0.08 matches T in normalised time: T = 40/7500 gives "
        f"log10 C_H min = {s['normalised_time_check']['log10_C_H_min']:.3f}",
        f"  Spearman rho of log10 C_H with the bounds at (eps_sat, eps_deg): {sens}",
        f"  Monte Carlo sampled the most sensitive uncertain bounds: "
        f"{', '.join(s['monte_carlo_sampled'])}",
        f"recommended operating point (admits 99 % of simulated samples): eps_sat = "
        f"{op['eps_sat']:.3g}, eps_deg = {op['eps_deg']:.3g}, C_H = {op['C_H']:.4g} "
        f"(log10 {op['log10_C_H']:.3f})",
        f"empirical check, {e['pairs']} admissible trajectory pairs: {e['violations']} "
        f"violations of the bound; bound / actual median {e['median_bound_over_actual']:.1f}, "
        f"min {e['min_bound_over_actual']:.1f}",
        f"  amplification of the inverse used here (H, dH/dt only): median "
        f"{e['median_actual_W1']:.1f}, 95th percentile {e['p95_actual_W1']:.1f} mmHg per "
        f"W1 unit",
    ])
