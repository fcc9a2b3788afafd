"""Sweep of the shared preprocessing (Savitzky-Golay window/order, Hampel despike).

Scores the algebraic inverse on simulated recordings for each setting and prints a table;
this is the measurement behind the defaults of
``baroinv.baroreflex.estimators.preprocess.PreprocessConfig``.

    python -m baroinv.comparisons.bench.preprocess [--n 12] [--duration 600] [--fs 5] [--noise 1]
"""

from __future__ import annotations

import argparse
import itertools
from dataclasses import replace

import numpy as np
from baroinv.baroreflex.data.synthetic import SyntheticConfig, generate
from baroinv.baroreflex.estimators.adaptive import WindowChoice
from baroinv.baroreflex.estimators.algebraic import AlgebraicConfig
from baroinv.baroreflex.estimators.preprocess import PreprocessConfig
from baroinv.baroreflex.run.pipeline import estimate_recording


def estimate(recording, params=None, config=None):
    """The algebraic estimate through the pipeline every command uses."""
    return estimate_recording(recording, "algebraic", params=params, config=config)


def sweep(recordings, windows, orders, base: PreprocessConfig) -> list[dict]:
    rows = []
    for w, o in itertools.product(windows, orders):
        # the window as given: the adaptive choice would pick its own and every row be one
        cfg = AlgebraicConfig(preprocess=replace(base, savgol_window_s=w, savgol_order=o),
                              window=WindowChoice(adaptive=False))
        scores = [estimate(r, config=cfg).metrics for r in recordings]
        row = {"window_s": w, "order": o}
        for var in ("P", "Psp"):
            for m in ("smape", "nrmse"):
                row[f"{var}_{m}"] = float(np.mean([s[var][m] for s in scores]))
        rows.append(row)
    return rows


def print_table(rows, title):
    print(f"\n{title}")
    print(f"{'window s':>9} {'order':>5} {'SMAPE P':>9} {'SMAPE Psp':>10} {'NRMSE P':>9} "
          f"{'NRMSE Psp':>10}")
    best = min(rows, key=lambda r: r["Psp_nrmse"])
    for r in rows:
        mark = "  <- best Psp NRMSE" if r is best else ""
        print(f"{r['window_s']:9.1f} {r['order']:5d} {r['P_smape']:9.4f} {r['Psp_smape']:10.4f} "
              f"{r['P_nrmse']:9.4f} {r['Psp_nrmse']:10.4f}{mark}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=12)
    ap.add_argument("--duration", type=float, default=600.0)
    ap.add_argument("--fs", type=float, default=5.0)
    ap.add_argument("--noise", type=float, default=1.0)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args(argv)
    windows = [4.0, 8.0, 12.0, 16.0, 20.0, 30.0]
    orders = [2, 3, 4]
    scenarios = {
        f"white noise {args.noise:g} bpm": SyntheticConfig(
            duration_s=args.duration, fs_hz=args.fs, noise_bpm=args.noise),
        "beat-quantised + 2 % ectopic spikes": SyntheticConfig(
            duration_s=args.duration, fs_hz=args.fs, beats=True, ectopic_rate=0.02),
    }
    for title, syn in scenarios.items():
        recs = list(generate(args.n, seed=args.seed, config=syn))
        print_table(sweep(recs, windows, orders, PreprocessConfig()),
                    f"{args.n} recordings, {args.duration:g} s at {args.fs:g} Hz, {title}")
    recs = list(generate(args.n, seed=args.seed, config=scenarios[
        "beat-quantised + 2 % ectopic spikes"]))
    print("\nHampel despike on beat-quantised + ectopic data (default Savitzky-Golay):")
    print(f"{'despike':>8} {'window s':>9} {'SMAPE Psp':>10} {'NRMSE Psp':>10}")
    for despike, hw in [(False, 0.0), (True, 2.0), (True, 4.0), (True, 8.0)]:
        pre = replace(PreprocessConfig(), despike=despike, hampel_window_s=hw or 4.0)
        s = [estimate(r, config=AlgebraicConfig(preprocess=pre)).metrics["Psp"] for r in recs]
        print(f"{despike!s:>8} {hw:9.1f} {np.mean([x['smape'] for x in s]):10.4f} "
              f"{np.mean([x['nrmse'] for x in s]):10.4f}")


if __name__ == "__main__":
    main()
