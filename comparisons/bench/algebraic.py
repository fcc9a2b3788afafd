"""Benchmark of the algebraic left-inverse: accuracy tables and compute time.

    python -m baroinv.comparisons.bench.algebraic        (also: make bench)
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from baroinv.baroreflex.data.synthetic import SyntheticConfig, draw_envelope, envelope, generate
from baroinv.baroreflex.estimators.algebraic import invert
from baroinv.baroreflex.model.equations import rates
from baroinv.baroreflex.model.left_inverse import Margins
from baroinv.baroreflex.model.parameters import Parameters
from baroinv.baroreflex.model.simulate import simulate
from baroinv.baroreflex.run.pipeline import estimate_recording


def estimate(recording, params=None, config=None):
    """The algebraic estimate through the pipeline every command uses."""
    return estimate_recording(recording, "algebraic", params=params, config=config)


def exact_derivative_errors(p: Parameters, n: int = 3) -> list[tuple[float, float]]:
    out = []
    for seed in range(n):
        desc = draw_envelope(np.random.default_rng(100 + seed), SyntheticConfig())
        t = np.arange(0.0, 1000.0 + 1e-9, 0.005)
        tr = simulate(t, envelope(t, desc), p, keep_every=20)
        dH, _ = rates(tr.H, tr.P, tr.Psp, p)
        r = invert(tr.t, tr.H, dH, p, Margins())
        out.append((np.max(np.abs(r["P"] - tr.P) / tr.P),
                    np.max(np.abs(r["Psp"] - tr.Psp) / tr.Psp)))
    return out


def accuracy_table(recs, title):
    scores = [estimate(r).metrics for r in recs]
    print(f"\n{title}")
    print(f"{'':22} {'SMAPE P':>16} {'SMAPE Psp':>16} {'NRMSE P':>16} {'NRMSE Psp':>16}")
    for label, key in (("algebraic inverse", ""), ("constant predictor", "constant_")):
        cells = []
        for m in ("smape", "nrmse"):
            for v in ("P", "Psp"):
                x = [s[v][key + m] for s in scores]
                cells.append(f"{np.mean(x):.2e} ± {np.std(x):.1e}" if np.mean(x) < 1e-3
                             else f"{np.mean(x):.4f} ± {np.std(x):.4f}")
        print(f"{label:22} " + " ".join(f"{c:>16}" for c in cells))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=12)
    args = ap.parse_args(argv)
    p = Parameters()

    print("Noise-free, exact dH/dt, 1000 s sampled at 10 Hz (max relative error):")
    for k, (eP, eU) in enumerate(exact_derivative_errors(p)):
        print(f"  recording {k}: P {eP:.2e}   Psp {eU:.2e}")

    accuracy_table(list(generate(3, seed=11, config=SyntheticConfig(duration_s=1000, fs_hz=10))),
                   "Noise-free, sampled at 10 Hz, 1000 s, 3 recordings (mean ± std)")
    accuracy_table(list(generate(args.n, seed=1, config=SyntheticConfig(
        duration_s=600, fs_hz=5, noise_bpm=1.0))),
        f"{args.n} recordings, 600 s at 5 Hz, 1 bpm white noise (mean ± std)")

    rec = next(generate(1, seed=3, config=SyntheticConfig(duration_s=1500, fs_hz=5,
                                                          noise_bpm=1.0)))
    times = []
    for _ in range(7):
        t0 = time.perf_counter()
        est = estimate(rec)
        times.append(time.perf_counter() - t0)
    print(f"\nCompute on a {len(rec)}-sample recording (median of 7): "
          f"{1e3 * np.median(times):.1f} ms  (Estimate.seconds {1e3 * est.seconds:.1f} ms, "
          "metrics excluded)")


if __name__ == "__main__":
    main()
