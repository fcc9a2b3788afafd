"""Benchmark of the amortized PIISNE (shipped weights) on held-out simulated test sets.

    python -m baroinv.comparisons.bench.amortized [--seeds 101,102,103] [--n 2] [--methods ...]
                                          [--faithful-n 1] [--folder 500] [--weights M.pt]

Per scenario of the suite (``baroinv.baroreflex.data.synthetic``: slow, fast, beats, noisy;
mismatch with
its true parameters given to every method; and "known": slow and fast recordings simulated
with the fixed non-nominal parameters H0 88 bpm, DeltaV 62 ml, delta_H 1.5 s^-1, also given),
``--n`` recordings for each of the held-out seeds ``TEST_SEEDS``. The suite's generators and
streams ([seed, index, scenario]) are not those of training (``baroinv.neural.windowed_data``:
[seed, index, 7919], seeds 0 and 10 000), so no test recording was seen in training.

Methods: amortized (shipped weights), faithful PIISNE (trained per recording, on that
recording, on the first ``--faithful-n`` recordings of each scenario: ~15 s or more each),
algebraic and OCP with their defaults, and the registered static method (the quasi-static
formula on its data-chosen smoothing: the floor). Scores:
P_sp and P SMAPE and NRMSE, mean and std over recordings (the metrics' default trimming).
Then: inference time of the amortized network on a 7501-sample recording (median of
repeats) and a folder of ``--folder`` recordings through ``baroinv solve``.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from baroinv.baroreflex.data.synthetic import Fast, Slow, scenario
from baroinv.baroreflex.estimators.metrics import score
from baroinv.baroreflex.model.parameters import Parameters

TEST_SEEDS = (101, 102, 103)
KNOWN = Parameters(H0_bpm=88.0, DeltaV=62.0, delta_H=1.5)
METHODS = ("amortized", "faithful", "algebraic", "ocp", "static")


@dataclass(frozen=True)
class KnownSlow(Slow):
    """Slow recordings simulated with :data:`KNOWN` parameters."""

    def draw_params(self, rng, nominal):
        return KNOWN


@dataclass(frozen=True)
class KnownFast(Fast):
    """Fast recordings simulated with :data:`KNOWN` parameters."""

    def draw_params(self, rng, nominal):
        return KNOWN


def test_sets(seeds, n) -> dict:
    """{scenario: [recording, ...]} of the held-out seeds."""
    out = {}
    for name in ("slow", "fast", "beats", "noisy", "mismatch"):
        sc = scenario(name)
        out[name] = [r for s in seeds for r in sc.recordings(n, seed=s)]
    out["known"] = [r for s in seeds for sc in (KnownSlow(), KnownFast())
                    for r in sc.recordings(max(1, n // 2), seed=s)]
    return out


def true_params(rec) -> Parameters:
    return Parameters.from_dict(rec.metadata["true_params"])


def run_method(method, rec, p, amortized):
    """-> {"t", "P", "Psp", "seconds"} of ``method`` on ``rec`` with parameters ``p``."""
    start = time.perf_counter()
    if method == "amortized":
        e = amortized.estimate(rec, p)
        out = {"t": e.t, "P": e.P, "Psp": e.Psp}
    elif method == "faithful":
        from baroinv.neural.estimator import PIISNE
        from baroinv.neural.train import TrainingCollapsed

        try:
            e = PIISNE(params=p).fit(rec, progress=False).estimate(rec)
        except TrainingCollapsed:
            return None
        out = {"t": e.t, "P": e.P, "Psp": e.Psp}
    else:  # algebraic, ocp, static: the pipeline every command uses
        from baroinv.baroreflex.run.pipeline import estimate_recording

        e = estimate_recording(rec, method, params=p)
        out = {"t": e.t, "P": e.P, "Psp": e.Psp}
    out["seconds"] = time.perf_counter() - start
    return out


def scores(rec, out) -> dict:
    return {v: score(out["t"], np.interp(out["t"], rec.t, getattr(rec, v)), out[v])
            for v in ("P", "Psp")}


def _cell(rows, v, key):
    x = [r[v][key] for r in rows]
    return f"{np.mean(x):.4f}±{np.std(x):.4f}"


def accuracy_table(sets, methods, amortized, faithful_n):
    print("\nHeld-out accuracy (mean ± std over recordings; P_sp and P; SMAPE, NRMSE)")
    print(f"{'scenario':9} {'method':10} {'n':>3} {'Psp SMAPE':>16} {'Psp NRMSE':>16} "
          f"{'P SMAPE':>16} {'P NRMSE':>16} {'s/rec':>6}")
    summary = {}
    for name, recs in sets.items():
        given = name in ("mismatch", "known")
        for method in methods:
            chosen = recs[:faithful_n] if method == "faithful" else recs
            rows, secs = [], []
            for rec in chosen:
                p = true_params(rec) if given else Parameters()
                out = run_method(method, rec, p, amortized)
                if out is None:
                    continue
                rows.append(scores(rec, out))
                secs.append(out["seconds"])
            if not rows:
                continue
            summary[(name, method)] = float(np.mean([r["Psp"]["smape"] for r in rows]))
            print(f"{name:9} {method:10} {len(rows):3d} {_cell(rows, 'Psp', 'smape'):>16} "
                  f"{_cell(rows, 'Psp', 'nrmse'):>16} {_cell(rows, 'P', 'smape'):>16} "
                  f"{_cell(rows, 'P', 'nrmse'):>16} {np.mean(secs):6.2f}", flush=True)
        if name == "mismatch" and "amortized" in methods:
            rows = [scores(r, run_method("amortized", r, Parameters(), amortized)) for r in recs]
            print(f"{name:9} {'amort.nom':10} {len(rows):3d} {_cell(rows, 'Psp', 'smape'):>16} "
                  f"{_cell(rows, 'Psp', 'nrmse'):>16} {_cell(rows, 'P', 'smape'):>16} "
                  f"{_cell(rows, 'P', 'nrmse'):>16}   (nominal parameters: the bias)")
    if ("fast", "amortized") in summary and ("fast", "static") in summary:
        print(f"\nfast: static / amortized P_sp SMAPE = "
              f"{summary[('fast', 'static')] / summary[('fast', 'amortized')]:.2f}x")
    return summary


def timing(amortized, repeats=21):
    rec = next(scenario("fast", duration_s=1500.0).recordings(1, seed=TEST_SEEDS[0]))
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        amortized.estimate(rec)
        times.append(time.perf_counter() - start)
    print(f"\nInference, {len(rec)} samples (one 1500 s recording at 5 Hz), {repeats} repeats: "
          f"median {1000 * statistics.median(times):.1f} ms, min {1000 * min(times):.1f} ms "
          f"(Estimate included: preprocessing, network, admissibility, metrics)")


def folder_time(n, weights):
    from baroinv.baroreflex.data.recording import write_recording_csv

    recs = list(scenario("fast").recordings(4, seed=TEST_SEEDS[0]))
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "in"
        src.mkdir()
        for k in range(n):
            write_recording_csv(recs[k % len(recs)], src / f"r{k:04d}.csv")
        cmd = [sys.executable, "-m", "baroinv.cli", "solve", str(src), "--method", "piisne",
               "--out", str(Path(tmp) / "out"), "--no-progress", "--jobs", "2"]
        if weights:
            cmd += ["--weights", weights]
        start = time.perf_counter()
        res = subprocess.run(cmd, capture_output=True, text=True,
                             env={**os.environ, "PYTHONPATH": os.getcwd()})
        wall = time.perf_counter() - start
        done = len(list((Path(tmp) / "out").glob("*.json")))
    print(f"\nFolder: {n} recordings of 600 s at 5 Hz through `baroinv solve --method piisne "
          f"--jobs 2`: {wall:.1f} s wall (process start-up included), {done} results, "
          f"exit {res.returncode}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default=",".join(map(str, TEST_SEEDS)))
    ap.add_argument("--n", type=int, default=2, help="recordings per seed and scenario")
    ap.add_argument("--methods", default=",".join(METHODS))
    ap.add_argument("--faithful-n", type=int, default=2)
    ap.add_argument("--folder", type=int, default=500, help="0 skips the folder timing")
    ap.add_argument("--weights", default="", help="amortized checkpoint (default: shipped)")
    ap.add_argument("--sections", default="accuracy,timing,folder")
    args = ap.parse_args(argv)
    from baroinv.neural.amortized import AmortizedPIISNE
    from baroinv.neural.amortized_checkpoint import shipped_weights

    sections, methods = args.sections.split(","), args.methods.split(",")
    amortized = None
    if "amortized" in methods or "timing" in sections:
        amortized = AmortizedPIISNE.load(args.weights or shipped_weights(), device="cpu")
    seeds = [int(s) for s in args.seeds.split(",")]
    if "accuracy" in sections:
        sets = test_sets(seeds, args.n)
        accuracy_table(sets, methods, amortized, args.faithful_n)
    if "timing" in sections:
        timing(amortized)
    if "folder" in sections and args.folder:
        folder_time(args.folder, args.weights)


if __name__ == "__main__":
    main()
