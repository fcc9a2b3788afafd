"""Benchmark of the inverse OCP against the algebraic inverse: accuracy, design choices,
corruptions, scaling in N (with peak memory) and the infeasible-data diagnostic.

    python -m baroinv.comparisons.bench.ocp [--sections
    accuracy,corruption,design,scaling,infeasible,
                                                solver,growth] [--sizes 3000,7501,30000]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time

import numpy as np
from baroinv.baroreflex.config import override
from baroinv.baroreflex.data.recording import Recording
from baroinv.baroreflex.data.synthetic import SyntheticConfig, generate
from baroinv.baroreflex.run.pipeline import estimate_recording
from baroinv.inverse_ocp.problem import OCPConfig


def algebraic(recording, params=None, config=None):
    """The algebraic estimate through the pipeline every command uses."""
    return estimate_recording(recording, "algebraic", params=params, config=config)


def ocp(recording, params=None, config=None):
    """The OCP estimate through the pipeline every command uses."""
    return estimate_recording(recording, "ocp", params=params, config=config)


VARS = (("P", "smape"), ("Psp", "smape"), ("P", "nrmse"), ("Psp", "nrmse"))
#: The default before issue 10: lambda 1, the fixed 12 s window, no prior mean, IPOPT's own
#: refinement and multiplier initialisation, NLP windows of 12 000 samples that overlap by
#: 1000 (200 s at the benchmark's 5 Hz).
_FORMER_WINDOWS = dict(window_samples=12000, overlap_s=200.0, min_overlaps=3)
PREVIOUS_DEFAULT = override(OCPConfig(), regularizer="tv2", lam=1.0, adaptive=False, kind="none",
                            min_refinement_steps=1, constr_mult_init_max=1000.0,
                            **_FORMER_WINDOWS)
#: Today's default with only the former windows: what the window change alone is worth.
OLD_WINDOWS = override(OCPConfig(), **_FORMER_WINDOWS)


def _built_and_solved(rec, config=None):
    """(estimate, seconds) of the OCP on ``rec``, its NLP built afresh (the cache cleared)."""
    from baroinv.inverse_ocp import transcription

    transcription._CACHE.clear()
    t0 = time.perf_counter()
    est = ocp(rec, config=config)
    return est, time.perf_counter() - t0


def _scaling_recording(N: int):
    """The benchmark's N-sample recording: 5 Hz, 1 bpm noise, seed 4 (a coarser simulation
    step keeps the 200 000-sample input quick to make: RK4 at 50 ms is still accurate to
    ~1e-7, and only the solver is timed)."""
    return next(generate(1, seed=4, config=SyntheticConfig(
        duration_s=(N - 1) / 5.0, fs_hz=5.0, noise_bpm=1.0,
        dt_sim_s=0.05 if N > 50000 else 0.005)))


def _row(label, ests, extra=""):
    ok = [e for e in ests if e.ok]
    cells = []
    for v, m in VARS:
        x = [e.metrics[v][m] for e in ok]
        cells.append(f"{np.mean(x):.4f} ± {np.std(x):.4f}" if x else "-")
    secs = np.mean([e.seconds for e in ests])
    print(f"{label:28} " + " ".join(f"{c:>16}" for c in cells)
          + f" {secs:8.2f} {len(ests) - len(ok):6d} {extra}")


def _header(title):
    print(f"\n{title}")
    print(f"{'':28} {'SMAPE P':>16} {'SMAPE Psp':>16} {'NRMSE P':>16} {'NRMSE Psp':>16} "
          f"{'sec/rec':>8} {'failed':>6}")


def _constant_row(ests):
    cells = []
    for v, m in VARS:
        x = [e.metrics[v][f"constant_{m}"] for e in ests if e.ok]
        cells.append(f"{np.mean(x):.4f} ± {np.std(x):.4f}")
    print(f"{'constant predictor':28} " + " ".join(f"{c:>16}" for c in cells))


def accuracy(n):
    recs = list(generate(n, seed=1, config=SyntheticConfig(duration_s=600, fs_hz=5,
                                                           noise_bpm=1.0)))
    _header(f"{n} recordings, 600 s at 5 Hz, 1 bpm white noise, nominal parameters (defaults)")
    o = [ocp(r) for r in recs]
    _row("ocp", o, f"iterations {np.mean([e.iterations or 0 for e in o]):.1f}")
    _row("algebraic", [algebraic(r) for r in recs])
    _constant_row(o)


def corruption(n):
    scenarios = {
        "(a) beat-quantised": dict(beats=True),
        "(b) beats + 2 % ectopic": dict(beats=True, ectopic_rate=0.02),
        "(c) 3 bpm white noise": dict(noise_bpm=3.0),
    }
    _header(f"Realistic corruptions, {n} recordings each, 600 s at 5 Hz (defaults)")
    for name, kw in scenarios.items():
        recs = list(generate(n, seed=2, config=SyntheticConfig(duration_s=600, fs_hz=5, **kw)))
        _row(f"{name} ocp", [ocp(r) for r in recs])
        _row(f"{name} algebraic", [algebraic(r) for r in recs])
    recs = list(generate(n, seed=2, config=SyntheticConfig(duration_s=600, fs_hz=5, beats=True,
                                                           ectopic_rate=0.02)))
    # without the despike the misfit check (rightly) refuses these; switch it off to see
    # what the loss alone does with the spikes
    raw = override(OCPConfig(), despike=False, misfit_sigmas=1e9)  # settings are finite
    _row("(b) no despike, LSQ*", [ocp(r, config=raw) for r in recs])
    _row("(b) no despike, Huber*", [ocp(r, config=override(raw, loss="huber")) for r in recs])
    print("  * misfit check off; with it on, both refuse every recording (spikes of 15-30 bpm "
          "are >100 sigma)")


def design(n):
    recs = list(generate(n, seed=3, config=SyntheticConfig(duration_s=600, fs_hz=5,
                                                           noise_bpm=1.0)))
    _header(f"Design choices, {n} recordings, 600 s at 5 Hz, 1 bpm noise")
    choices = [("trapezoidal, tv2+tv (default)", OCPConfig())]
    base = OCPConfig()
    choices += [(f"radau degree {d}", override(base, scheme="radau", degree=d))
                for d in (1, 2, 3)]
    choices += [(f"tv2+tv lambda {lam:g}", override(OCPConfig(), lam=lam)) for lam in (0.5, 2.0)]
    choices += [("tv2 alone (lambda from the data)", override(OCPConfig(), regularizer="tv2"))]
    choices += [(f"tv lambda {lam:g}", override(OCPConfig(), regularizer="tv", lam=lam))
                for lam in (0.5, 1.0, 2.0)]
    choices += [(f"quadratic lambda {lam:g}", override(base, regularizer="quadratic", lam=lam))
                for lam in (0.03, 0.1, 0.3)]
    choices += [("C_LI as explicit rows", override(OCPConfig(), li_constraints="explicit"))]
    for label, cfg in choices:
        ests = [ocp(r, config=cfg) for r in recs]
        _row(label, ests, f"iterations {np.mean([e.iterations or 0 for e in ests]):.1f}")


def _one_size(path: str) -> dict:
    """Run in a fresh process: read one recording, build + solve it; peak memory."""
    import resource

    from baroinv.baroreflex.data.recording import read_recording_csv
    from baroinv.baroreflex.estimators.adaptive import choose_window_s

    rec = read_recording_csv(path)
    N = len(rec)
    times, previous, choice = [], [], []
    for _ in range(3 if N <= 30000 else 1):
        est, seconds = _built_and_solved(rec)  # build + solve, every run
        times.append(seconds)
        if N <= 30000:  # the previous default in the same process: lambda 1, 12 s window
            previous.append(_built_and_solved(rec, PREVIOUS_DEFAULT)[1])
        t0 = time.perf_counter()
        choose_window_s(rec.H, float(rec.t[1] - rec.t[0]))
        choice.append(time.perf_counter() - t0)
    return {"N": N, "seconds": float(np.median(times)), "windows": est.extra["windows"],
            "previous_seconds": float(np.median(previous)) if previous else float("nan"),
            "choice_seconds": float(np.median(choice)), "lam": est.extra["lam"],
            "build": est.extra["build_seconds"], "iterations": est.iterations,
            "status": est.status, "Psp_nrmse": est.metrics.get("Psp", {}).get("nrmse"),
            "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024}


def scaling(sizes):
    import tempfile

    from baroinv.baroreflex.data.recording import write_recording_csv

    print("\nCompute per recording (build + solve, median of 3; 200 000 once), peak memory of "
          "a process that reads the CSV and solves it (5 Hz, 1 bpm noise)")
    print("  'previous' = the former default (lambda 1, 12 s window, IPOPT's refinement and "
          "multiplier defaults, NLP windows of 12 000 samples sharing 1000) in the same process; "
          "'choice' = the adaptive window/lambda choice alone")
    print(f"{'N':>8} {'windows':>7} {'seconds':>8} {'us/sample':>9} {'build s':>8} "
          f"{'iters':>6} {'peak RSS MB':>11} {'NRMSE Psp':>9} {'previous s':>10} "
          f"{'ratio':>6} {'choice ms':>9} {'lambda':>7}")
    with tempfile.TemporaryDirectory() as tmp:
        for N in sizes:
            rec = _scaling_recording(N)
            path = f"{tmp}/n{N}.csv"
            write_recording_csv(rec, path)
            out = subprocess.run([sys.executable, "-m", "baroinv.comparisons.bench.ocp",
                                  "--one-size", path], capture_output=True, text=True, check=True)
            r = json.loads(out.stdout.strip().splitlines()[-1])
            print(f"{r['N']:8d} {r['windows']:7d} {r['seconds']:8.2f} "
                  f"{1e6 * r['seconds'] / r['N']:9.1f} {r['build']:8.2f} {r['iterations']:6d} "
                  f"{r['peak_rss_mb']:11.0f} {r['Psp_nrmse']:9.4f} "
                  f"{r['previous_seconds']:10.2f} {r['seconds'] / r['previous_seconds']:6.2f} "
                  f"{1e3 * r['choice_seconds']:9.1f} {r['lam']:7.3g}", flush=True)


def growth(small: int, large: int, rounds: int):
    """Cost growth from ``small`` to ``large`` samples (us per sample, large / small), in
    paired rounds: each round times both sizes back to back, so a slow spell of the machine
    moves both (the per-size table above times each size in its own process, minutes apart)."""
    recs = {N: _scaling_recording(N) for N in (small, large)}
    configs = {"default": OCPConfig(), "old windows": OLD_WINDOWS, "previous": PREVIOUS_DEFAULT}
    print(f"\nCost growth {small} -> {large} samples (5 Hz, 1 bpm noise; the whole estimate; "
          f"{rounds} paired rounds; 1.00 = linear); 'old windows' = the default with the "
          "former windows (12 000 samples sharing 1000), 'previous' = the former default")
    ratios = {label: [] for label in configs}
    for _ in range(rounds):
        for label, cfg in configs.items():
            seconds = {N: _built_and_solved(rec, cfg)[1] / N for N, rec in recs.items()}
            ratios[label].append(seconds[large] / seconds[small])
    for label, r in ratios.items():
        print(f"  {label:11} per round {' '.join(f'{x:.3f}' for x in r)}   median "
              f"{np.median(r):.3f}")


def solver(n):
    """IPOPT's default refinement and multiplier initialisation against the defaults here
    (``SolverOptions``), on the same recordings of every scenario (seed 540)."""
    from baroinv.baroreflex.data.synthetic import SCENARIOS, scenario

    ipopt_defaults = override(OCPConfig(), min_refinement_steps=1, constr_mult_init_max=1000.0)
    print(f"\nIPOPT options, {n} recordings of 600 s per scenario (seed 540), build + solve; "
          "'IPOPT defaults' = min_refinement_steps 1, constr_mult_init_max 1000")
    print(f"{'scenario':10} {'status same':>11} {'max |dSMAPE Psp|':>16} "
          f"{'iters (IPOPT/ours)':>18} {'s (IPOPT defaults)':>18} {'s (ours)':>8}")
    totals = [0.0, 0.0]
    for name in SCENARIOS:
        same, diff, iters, secs = True, 0.0, [0, 0], [0.0, 0.0]
        for rec in scenario(name, duration_s=600).recordings(n, seed=540):
            out = []
            for k, cfg in enumerate((ipopt_defaults, OCPConfig())):
                est, seconds = _built_and_solved(rec, cfg)
                secs[k] += seconds
                iters[k] += est.iterations or 0
                out.append(est)
            same &= out[0].status == out[1].status
            if out[0].ok and out[1].ok:
                diff = max(diff, abs(out[0].metrics["Psp"]["smape"]
                                     - out[1].metrics["Psp"]["smape"]))
        totals = [totals[0] + secs[0], totals[1] + secs[1]]
        print(f"{name:10} {str(same):>11} {diff:16.1e} {iters[0]:>9d}/{iters[1]:<8d} "
              f"{secs[0]:18.2f} {secs[1]:8.2f}")
    print(f"total time ratio (ours / IPOPT defaults): {totals[1] / totals[0]:.3f}")


def infeasible():
    rec = next(generate(1, seed=5, config=SyntheticConfig(duration_s=300, fs_hz=5,
                                                          noise_bpm=1.0)))
    H = rec.H.copy()
    dip = (rec.t > 120) & (rec.t < 135)
    H[dip] = 45.0 + np.random.default_rng(0).normal(0, 1, dip.sum())
    est = ocp(Recording(rec.t, H, name="dip45"))
    print(f"\nInfeasible data (H dips to 45 bpm for 15 s): status {est.status}\n  {est.message}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sections", default="accuracy,corruption,design,scaling,growth,infeasible")
    ap.add_argument("--n", type=int, default=12)
    ap.add_argument("--sizes", default="3000,7500,30000,200000")
    ap.add_argument("--rounds", type=int, default=5, help="paired rounds of 'growth'")
    ap.add_argument("--one-size", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.one_size:
        print(json.dumps(_one_size(args.one_size)))
        return
    sections = args.sections.split(",")
    if "accuracy" in sections:
        accuracy(args.n)
    if "corruption" in sections:
        corruption(args.n)
    if "design" in sections:
        design(min(args.n, 4))
    if "solver" in sections:
        solver(3)
    if "scaling" in sections:
        scaling([int(x) for x in args.sizes.split(",")])
    if "growth" in sections:
        sizes = sorted(int(x) for x in args.sizes.split(",") if int(x) <= 30000)
        if len(sizes) < 2:
            ap.error("growth needs two --sizes of at most 30000 samples")
        growth(sizes[0], sizes[-1], args.rounds)
    if "infeasible" in sections:
        infeasible()


if __name__ == "__main__":
    main()
