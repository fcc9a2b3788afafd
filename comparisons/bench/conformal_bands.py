"""Coverage of the split-conformal credible bands (amortized PIISNE, algebraic inverse) on
simulated scenarios.

    python -m baroinv.comparisons.bench.conformal_bands [--method piisne_amortized|algebraic]
                                                [--seeds 910,911]      # held-out seeds
    python -m baroinv.comparisons.bench.conformal_bands --method M --calibrate  # seeds 900, 901

Prints, per scenario: coverage of the 90 % P_sp and P bands, median P_sp width, P_sp RMSE,
width / RMSE (Gaussian errors give 3.29) and the band's cost against the estimate alone.
With ``--calibrate`` it fits the scale coefficients and the pooled score quantiles
(:func:`baroinv.baroreflex.estimators.conformal.calibrate_table`) that the method's table carries.
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from baroinv.baroreflex.config import override
from baroinv.baroreflex.data.synthetic import scenario
from baroinv.baroreflex.estimators import registry as methods
from baroinv.baroreflex.estimators.conformal import calibrate_table, recording_noise
from baroinv.baroreflex.estimators.metrics import scored_mask
from baroinv.baroreflex.model.parameters import Parameters

SCENARIOS = ("slow", "fast", "beats", "noisy", "mismatch")
CALIBRATION_SEEDS = (900, 901)
HELD_OUT_SEEDS = (910, 911)


def run(method: str, seeds, n: int, level: float):
    """Table of ``method``'s band on ``seeds``; -> per scenario the samples (estimate, scored
    mask, sigma_hat, |errors|) for calibration."""
    m_ = methods.get(method)
    solve, config = m_.estimate, m_.default_config()
    with_band, without = override(config, level=level), override(config, level=0.0)
    rows, samples = [], {}
    for name in SCENARIOS:
        cov_s, cov_p, width, sq, cost = [], [], [], [], []
        for seed in seeds:
            for rec in scenario(name, duration_s=600).recordings(n, seed=seed):
                p = Parameters.from_dict(rec.metadata["true_params"]) \
                    if name == "mismatch" else None
                t0 = time.perf_counter()
                solve(rec, p, without)
                t1 = time.perf_counter()
                est = solve(rec, p, with_band)
                t2 = time.perf_counter()
                cost.append((t2 - t1) / (t1 - t0))
                b = est.extra["band"]
                cov_s.append(b["Psp_coverage"])
                cov_p.append(b["P_coverage"])
                width.append(b["Psp_median_width_mmHg"])
                m = scored_mask(est.t, None, est.flags)
                sigma = recording_noise(rec)
                errors = {v: np.abs(getattr(est, v) - np.interp(est.t, rec.t, getattr(rec, v)))
                          for v in ("P", "Psp")}
                sq.append(np.mean(errors["Psp"][m] ** 2))
                samples.setdefault(name, []).append((est, m, sigma, errors))
        rmse = float(np.sqrt(np.mean(sq)))
        rows.append((name, len(cov_s), np.mean(cov_s), np.mean(cov_p), np.median(width), rmse,
                     np.median(width) / rmse, np.median(cost)))
    print(f"\n{method}, {level:.0%} bands, seeds {', '.join(map(str, seeds))}, "
          f"{n} recordings of 600 s per seed and scenario")
    print(f"{'scenario':10} {'n':>3} {'cov Psp':>8} {'cov P':>7} {'width':>7} {'RMSE':>7} "
          f"{'w/RMSE':>7} {'cost':>6}")
    for r in rows:
        print(f"{r[0]:10} {r[1]:3d} {r[2]:8.3f} {r[3]:7.3f} {r[4]:7.2f} {r[5]:7.3f} "
              f"{r[6]:7.2f} {r[7]:6.2f}")
    print("(width: median P_sp band width [mmHg]; RMSE of P_sp [mmHg]; cost: with band / "
          "without, same recording)")
    return samples


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calibrate", action="store_true", help="run on the calibration seeds "
                    "and print the pooled score quantiles")
    ap.add_argument("--method", default="piisne_amortized",
                    choices=("piisne_amortized", "algebraic"))
    ap.add_argument("--seeds", help="comma-separated seeds (default: held-out 910,911; "
                    "with --calibrate 900,901)")
    ap.add_argument("--n", type=int, default=3, help="recordings per seed and scenario")
    args = ap.parse_args(argv)
    seeds = (tuple(int(s) for s in args.seeds.split(",")) if args.seeds else
             CALIBRATION_SEEDS if args.calibrate else HELD_OUT_SEEDS)
    samples = run(args.method, seeds, args.n, 0.9)
    if args.calibrate:
        table = calibrate_table(samples, with_factor=args.method in ("algebraic",
                                                                    "piisne_amortized"))
        for name in ("Psp", "P"):
            print(f"{name}: coef {table.coef[name]}, quantiles {table.quantiles[name]}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
