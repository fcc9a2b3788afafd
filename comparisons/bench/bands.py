"""Credible bands: coverage, width and cost of the OCP's Laplace band on the scenario suite.

    python -m baroinv.comparisons.bench.bands [--n 4] [--seeds 700,701] [--fit-seeds 600]
        [--duration 600] [--scenarios slow,fast,beats,noisy] [--cost] [--real DIR]

Per scenario (5 Hz, nominal parameters, the shipped defaults of the OCP, band included):
coverage of the 90 % P_sp and P bands (fraction of scored samples whose truth lies inside),
median P_sp band width, P_sp RMSE, width / RMSE (Gaussian errors give 2 x 1.645 = 3.29) and
the band's share of the solve time. ``--fit-seeds`` first fits the calibration factor
``BandOptions.scale`` on those seeds (the scale that keeps every scenario's coverage
furthest inside the target [0.85, 0.95], :func:`fit_scale`) and prints it; the table on
``--seeds`` (held out) then uses the config's scale, i.e. what ships. ``--cost``: OCP with
bands / point solve on a 3951-sample recording (median of 3 warm runs), and one warm-started
re-solve / point solve (the unit cost of a parametric bootstrap). ``--real DIR``: ingested
recordings with measured pressure, calibrated on their first 60 s (``--calibrate bp``),
coverage of the measured MAP by the P band.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np
from baroinv.baroreflex.config import override
from baroinv.baroreflex.data.synthetic import scenario
from baroinv.baroreflex.estimators.metrics import scored_mask
from baroinv.baroreflex.model.parameters import Parameters
from baroinv.baroreflex.run.pipeline import estimate_recording
from baroinv.inverse_ocp.problem import OCPConfig
from scipy.stats import norm


def estimate(recording, params=None, config=None):
    """The ocp estimate through the pipeline every command uses."""
    return estimate_recording(recording, "ocp", params=params, config=config)

SCENARIO_NAMES = ("slow", "fast", "beats", "noisy")


def recording_row(rec, est, scen: str) -> dict:
    """Coverage, width and error of one estimate; standardised P_sp errors for calibration."""
    m = scored_mask(est.t, None, est.flags)
    truth = {k: np.interp(est.t, rec.t, getattr(rec, k))[m] for k in ("P", "Psp")}
    b = {k: v[m] for k, v in est.bands.items()}
    band = est.extra["band"]
    half = 0.5 * (b["Psp_hi"] - b["Psp_lo"])
    sd = half / (norm.ppf(0.5 + band["level"] / 2) * band["scale"])
    err = est.Psp[m] - truth["Psp"]
    return {
        "scenario": scen, "name": rec.name,
        "cov_Psp": float(np.mean((b["Psp_lo"] <= truth["Psp"]) & (truth["Psp"] <= b["Psp_hi"]))),
        "cov_P": float(np.mean((b["P_lo"] <= truth["P"]) & (truth["P"] <= b["P_hi"]))),
        "width_Psp": float(np.median(2 * half)),
        "rmse_Psp": float(np.sqrt(np.mean(err**2))),
        "band_s": float(band["seconds"]), "seconds": float(est.seconds),
        "z": np.abs(err) / np.maximum(sd, 1e-12),
    }


def run_set(scenarios, n, seed, duration, config) -> list[dict]:
    rows = []
    for scen in scenarios:
        for rec in scenario(scen, duration_s=duration).recordings(n, seed):
            est = estimate(rec, Parameters(), config)
            if not est.ok or not est.bands:
                print(f"  {scen}/{rec.name}: {est.status}: {est.message}")
                continue
            rows.append(recording_row(rec, est, scen))
    return rows


def coverage_at(rows, scale: float, level: float = 0.9) -> dict:
    """Per scenario, the mean coverage over recordings the band would have with ``scale``
    times its standard deviation."""
    z = norm.ppf(0.5 + level / 2)
    out = {}
    for s in dict.fromkeys(r["scenario"] for r in rows):
        out[s] = float(np.mean([np.mean(r["z"] <= scale * z) for r in rows
                                if r["scenario"] == s]))
    return out


def fit_scale(rows, target=(0.85, 0.95), level: float = 0.9) -> float:
    """The factor on the standard deviation (relative to the one the rows were computed
    with) that keeps every scenario's coverage furthest inside ``target``: it maximises the
    smallest margin min(cov - lo, hi - cov) over scenarios (grid 0.70-1.50, step 0.005)."""
    grid = np.arange(0.70, 1.5001, 0.005)
    margins = []
    for k in grid:
        cov = coverage_at(rows, k, level).values()
        margins.append(min(min(c - target[0], target[1] - c) for c in cov))
    return float(grid[int(np.argmax(margins))])


def table(rows) -> list[str]:
    lines = [f"{'scenario':<9} {'n':>2} {'cov P_sp':>9} {'cov P':>7} {'width':>7} "
             f"{'RMSE':>6} {'w/RMSE':>7} {'band s':>7} {'solve s':>8}",
             "-" * 70]
    for s in dict.fromkeys(r["scenario"] for r in rows):
        rs = [r for r in rows if r["scenario"] == s]
        width = np.median([r["width_Psp"] for r in rs])
        rmse = np.sqrt(np.mean([r["rmse_Psp"] ** 2 for r in rs]))
        lines.append(f"{s:<9} {len(rs):>2} {np.mean([r['cov_Psp'] for r in rs]):>9.3f} "
                     f"{np.mean([r['cov_P'] for r in rs]):>7.3f} {width:>7.3f} {rmse:>6.3f} "
                     f"{width / rmse:>7.2f} {np.mean([r['band_s'] for r in rs]):>7.3f} "
                     f"{np.mean([r['seconds'] for r in rs]):>8.3f}")
    return lines


def cost(config, repeats: int = 3) -> list[str]:
    """With bands / point solve, and a warm re-solve / point solve, on 3951 samples."""
    from baroinv.inverse_ocp import transcription

    # 790 s at 5 Hz: one NLP under the default window (4000 samples), so that the warm
    # re-solve below finds it in the cache (a longer recording is solved in windows)
    rec = next(iter(scenario("slow", duration_s=790.0).recordings(1, 900)))
    p = Parameters()
    point = override(config, level=0.0)
    estimate(rec, p, point)  # build the NLP once: both timings reuse it
    t_point, t_band, t_resolve, t_own = [], [], [], []
    for _ in range(repeats):
        e0 = estimate(rec, p, point)
        t_point.append(e0.seconds)
        e1 = estimate(rec, p, config)
        t_band.append(e1.seconds)
        t_own.append(e1.extra["band"]["seconds"])
    nlp = next(v for k, v in transcription._CACHE.items() if k[0] == rec.t.size)
    x_star = None
    sigma, dt = e0.extra["noise_bpm"], float(np.diff(rec.t)[0])
    for _ in range(repeats):  # the estimate's own weights (its prior mean is ~0 on slow)
        start = time.perf_counter()
        sol = nlp.solve(rec.H, np.ones(rec.t.size), sigma, e0.extra["lam"] / sigma, dt,
                        nlp.initial_guess(e0.H, e0.P, e0.Psp, dt) if x_star is None
                        else x_star, lam_tv=e0.extra["lam_tv"] / sigma)
        x_star = sol["x"]
        t_resolve.append(time.perf_counter() - start)
    tp, tb, tr, to = (float(np.median(v)) for v in (t_point, t_band, t_resolve, t_own))
    return [f"cost on {rec.t.size} samples (median of {repeats}, NLP built once): point solve "
            f"{tp:.3f} s, with bands {tb:.3f} s, ratio {tb / tp:.2f}; the band's own "
            f"computation {to:.3f} s, (point + band) / point = {(tp + to) / tp:.2f}; one "
            f"warm-started re-solve {tr:.3f} s = {tr / tp:.2f} x the point solve"]


def real(folder, config) -> list[str]:
    """Coverage of the measured MAP by the P band (scored samples after the 60 s calibration
    window), after calibration on the first 60 s; P width median [mmHg], RMSE of P [mmHg],
    mean sd of P from the calibrated H0/DeltaV alone [mmHg]."""
    from baroinv.baroreflex.data.recording import read_recording_csv
    from baroinv.baroreflex.run.calibration import Calibration

    lines = [f"{'recording':<28} {'cov MAP':>8} {'P width':>8} {'RMSE P':>7} "
             f"{'param sd':>8} {'status'}"]
    for path in sorted(Path(folder).glob("*.csv")):
        if path.name.endswith(".events.csv"):
            continue
        try:
            rec = read_recording_csv(path)
        except Exception as err:  # one bad file never stops the table
            lines.append(f"{path.stem:<28} unreadable: {err}")
            continue
        if rec.P is None:
            continue
        est = estimate_recording(rec, "ocp", params=Parameters(), config=config,
                                 calibration=Calibration("bp", 60.0))
        if not est.ok or not est.bands:
            lines.append(f"{path.stem:<28} {'-':>8} {'-':>8} {'-':>7} {'-':>8} {est.status}: "
                         f"{est.message[:60]}")
            continue
        m = scored_mask(est.t, None, est.flags) & (est.t >= rec.t[0] + 60.0)
        truth = np.interp(est.t, rec.t, rec.P)
        inside = (est.bands["P_lo"] <= truth) & (truth <= est.bands["P_hi"])
        width = np.median((est.bands["P_hi"] - est.bands["P_lo"])[m])
        rmse = np.sqrt(np.mean((est.P - truth)[m] ** 2))
        param_sd = est.extra["band"].get("P_parameter_sd_mean_mmHg", float("nan"))
        lines.append(f"{path.stem:<28} {np.mean(inside[m]):>8.3f} {width:>8.2f} {rmse:>7.2f} "
                     f"{param_sd:>8.2f} {est.status}")
    return lines


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=4)
    ap.add_argument("--seeds", default="700")
    ap.add_argument("--fit-seeds", default="")
    ap.add_argument("--duration", type=float, default=600.0)
    ap.add_argument("--scenarios", default=",".join(SCENARIO_NAMES))
    ap.add_argument("--cost", action="store_true")
    ap.add_argument("--real", metavar="DIR")
    ap.add_argument("--tv-smoothing", type=float, help="try another BandOptions.tv_smoothing")
    args = ap.parse_args(argv)
    start = time.perf_counter()
    scenarios = args.scenarios.split(",")
    config = OCPConfig()
    if args.tv_smoothing is not None:
        config = override(config, tv_smoothing=args.tv_smoothing)
    if args.fit_seeds:
        rows = [r for s in args.fit_seeds.split(",")
                for r in run_set(scenarios, args.n, int(s), args.duration, config)]
        print(f"fit on seeds {args.fit_seeds} (scale {config.band.scale:g} in the config):")
        print("\n".join(table(rows)))
        k = fit_scale(rows)
        print(f"fitted scale: {k:.3f} (coverage on the fit seeds then "
              + ", ".join(f"{s} {c:.3f}" for s, c in coverage_at(rows, k).items()) + ")\n")
    rows = [r for s in args.seeds.split(",")
            for r in run_set(scenarios, args.n, int(s), args.duration, config)]
    print(f"OCP 90 % band (scale {config.band.scale:g}, tv_smoothing "
          f"{config.band.tv_smoothing:g}); seeds {args.seeds}, "
          f"{args.n} x {args.duration:g} s at 5 Hz per scenario and seed; coverage mean over "
          "recordings, width median, RMSE pooled [mmHg]")
    print("\n".join(table(rows)))
    k = fit_scale(rows) if rows else float("nan")
    print(f"scale keeping every scenario furthest inside [0.85, 0.95] on these seeds: "
          f"{k:.3f} (coverage then "
          + ", ".join(f"{s} {c:.3f}" for s, c in coverage_at(rows, k).items()) + ")"
          if rows else "")
    if args.cost:
        print("\n".join(cost(config)))
    if args.real:
        print("\n".join(real(args.real, config)))
    print(f"\n{time.perf_counter() - start:.0f} s")
    return rows


if __name__ == "__main__":
    main()
