"""Benchmark of PIISNE: within-subject held-out accuracy (default recipe and the paper's
protocol verbatim), cross-subject accuracy over seeds, compute, and the L_ID ablation.

    python -m baroinv.comparisons.bench.piisne [--sections within,cross,timing,ablation,real]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np
from baroinv.baroreflex.data.synthetic import SyntheticConfig, generate
from baroinv.baroreflex.run.pipeline import estimate_recording
from baroinv.neural.estimator import PIISNE
from baroinv.neural.train import PIISNEConfig, TrainingCollapsed


def algebraic(recording, params=None, config=None):
    """The algebraic estimate through the pipeline every command uses."""
    return estimate_recording(recording, "algebraic", params=params, config=config)

SIM = SyntheticConfig(duration_s=3000, fs_hz=5, noise_bpm=1.0)


def _fit(rec, cfg):
    try:
        return PIISNE(cfg).fit(rec, progress=False)
    except TrainingCollapsed:
        return None


def _fmt(ms, v):
    s = [m[v]["smape"] for m in ms]
    n = [m[v]["nrmse"] for m in ms]
    return f"{np.mean(s):.4f} ± {np.std(s):.4f}  {np.mean(n):.4f} ± {np.std(n):.4f}"


def within(n):
    recs = list(generate(n, seed=51, config=SIM))
    print(f"\nWithin-subject: {n} recordings of 3000 s at 5 Hz, 1 bpm noise; train on the first "
          "7500 samples, score the held-out 7500 (SMAPE mean ± std, NRMSE mean ± std)")
    print(f"{'':34} {'P':>34} {'Psp':>34} {'collapsed':>9} {'train s':>8}")
    held = [r.slice(7500, len(r)) for r in recs]
    for label, cfg in (("PIISNE default (adam_lbfgs)", PIISNEConfig()),
                       ("PIISNE paper protocol verbatim", PIISNEConfig.paper())):
        ms, secs, fails = [], [], 0
        for r, h in zip(recs, held, strict=True):
            m = _fit(r, cfg)
            if m is None:
                fails += 1
                continue
            secs.append(m.info["seconds"])
            ms.append(m.estimate(h).metrics)
        print(f"{label:34} {_fmt(ms, 'P') if ms else '-':>34} {_fmt(ms, 'Psp') if ms else '-':>34}"
              f" {fails:9d} {np.mean(secs) if secs else 0:8.1f}")
    ms = [algebraic(h).metrics for h in held]
    print(f"{'algebraic inverse (same samples)':34} {_fmt(ms, 'P'):>34} {_fmt(ms, 'Psp'):>34}")


def cross(seeds, n_targets):
    recs = list(generate(n_targets + 1, seed=52, config=replace(SIM, duration_s=2000)))
    src, targets = recs[0], recs[1:]
    print(f"\nCross-subject: one model from a 2000 s recording (7500 samples), applied to "
          f"{n_targets} others, {seeds} seeds (mean over targets of P_sp SMAPE)")
    print(f"{'variant':34} {'seed':>4} {'Psp SMAPE':>10} {'Psp NRMSE':>10} {'P SMAPE':>8} "
          f"{'outside range':>13}")
    for label, cfg in (("default (time input off)", PIISNEConfig()),
                       ("default + virtual points", PIISNEConfig(virtual_points=2000)),
                       ("time input on (paper's input)", PIISNEConfig(time_input="normalised"))):
        passed, collapsed = 0, 0
        for seed in range(seeds):
            m = _fit(src, replace(cfg, seed=seed))
            if m is None:
                collapsed += 1
                print(f"{label:34} {seed:4d} collapsed")
                continue
            ests = [m.estimate(t) for t in targets]
            su = np.mean([e.metrics["Psp"]["smape"] for e in ests])
            passed += su <= 0.012
            print(f"{label:34} {seed:4d} {su:10.4f} "
                  f"{np.mean([e.metrics['Psp']['nrmse'] for e in ests]):10.4f} "
                  f"{np.mean([e.metrics['P']['smape'] for e in ests]):8.4f} "
                  f"{np.mean([e.extra['frac_outside_training_H_range'] for e in ests]):13.3f}")
        print(f"  -> {label}: {passed}/{seeds} seeds with mean P_sp SMAPE <= 0.012, "
              f"{collapsed} collapsed")


def timing():
    rec = next(generate(1, seed=53, config=replace(SIM, duration_s=2000)))
    m = PIISNE(PIISNEConfig()).fit(rec, progress=False)
    t = []
    for _ in range(10):
        t0 = time.perf_counter()
        m.estimate(rec)
        t.append(time.perf_counter() - t0)
    print(f"\nCompute: training on {m.info['n_train']} samples {m.info['seconds']:.1f} s "
          f"(1 thread, CPU); inference on a {len(rec)}-sample recording "
          f"{1e3 * np.median(t):.1f} ms (median of 10)")


def ablation(recs, label, seeds):
    print(f"\nAblation of L_ID on {label}: {len(recs)} recordings x {seeds} seeds")
    print(f"{'':16} {'collapsed':>9} {'H NRMSE':>16} {'P SMAPE':>16} {'Psp SMAPE':>16} "
          f"{'frac outside A_stab':>20}")
    for name, use in (("with L_ID", True), ("without L_ID", False)):
        fails, rows = 0, []
        for r in recs:
            for seed in range(seeds):
                m = _fit(r, PIISNEConfig(seed=seed, use_li_loss=use))
                if m is None:
                    fails += 1
                    continue
                held = r.slice(min(7500, len(r) - 50), len(r))
                e = m.estimate(held)
                rows.append((e.metrics["H"]["nrmse"], e.metrics.get("P", {}).get("smape"),
                             e.metrics.get("Psp", {}).get("smape"),
                             e.admissibility["frac_outside_A_stab"]))

        def col(k, rows=rows):
            x = [r[k] for r in rows if r[k] is not None]
            return f"{np.mean(x):.4f} ± {np.std(x):.4f}" if x else "-"

        print(f"{name:16} {fails:9d} {col(0):>16} {col(1):>16} {col(2):>16} {col(3):>20}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sections", default="within,cross,timing,ablation,real")
    ap.add_argument("--seeds", type=int, default=10)
    args = ap.parse_args(argv)
    s = args.sections.split(",")
    if "timing" in s:
        timing()
    if "within" in s:
        within(5)
    if "cross" in s:
        cross(args.seeds, 10)
    if "ablation" in s:
        ablation(list(generate(3, seed=54, config=SIM)), "simulated (3000 s, 1 bpm)", 3)
    if "real" in s:
        from baroinv.baroreflex.data.paths import shared_data_dir
        from baroinv.baroreflex.data.readers import read_empatica_hr

        data = shared_data_dir()
        if data is None:
            print("\n(../shared/data absent: real-data ablation skipped)")
        else:
            recs = [read_empatica_hr(data / "stress_predict" / f"S{k:02d}" / "HR.csv")
                    for k in (1, 2, 5, 7)]
            ablation(recs, "stress_predict wrist HR (1 Hz; held-out after 7500 samples)", 2)


if __name__ == "__main__":
    main()
