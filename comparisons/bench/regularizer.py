"""The OCP's regulariser on the scenario suite: the default ("tv2+tv") against the slope's
total variation alone ("tv2", the former default), the static and algebraic inverses beside
them, over several seeds; pooled, per seed and paired per recording.

    python -m baroinv.comparisons.bench.regularizer [--seeds 1400-1409] [--n 4] [--jobs 2]
        [--scenarios slow,fast,beats,noisy,mismatch,mixed]

Recordings are drawn fresh from each scenario class (600 s at 5 Hz); ``mismatch`` is
estimated with the nominal and with the true parameters. Every method runs with its
defaults (the data-adaptive choices included); only the OCP's regulariser differs between
the two OCP columns.
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict

import numpy as np
from baroinv.baroreflex.data.synthetic import SCENARIOS, scenario
from baroinv.baroreflex.model.parameters import Parameters
from baroinv.baroreflex.run.batch import TaskResult, run_batch
from baroinv.baroreflex.run.pipeline import build_config, estimate_recording

#: column -> (registered method, OCP regulariser or None for the method's default)
COLUMNS = {"static": ("static", None), "algebraic": ("algebraic", None),
           "ocp, tv2": ("ocp", "tv2"), "ocp, tv2+tv": ("ocp", None)}


def parse_seeds(text: str) -> list[int]:
    """"1400-1403,1500" -> [1400, 1401, 1402, 1403, 1500]."""
    seeds = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        seeds += list(range(int(lo), int(hi or lo) + 1))
    return seeds


def recording_task(rec) -> TaskResult:
    """Every column on one recording (and with its true parameters where they differ)."""
    nominal = Parameters()
    variants = [("nominal", nominal)]
    true = rec.metadata.get("true_params")
    if true and Parameters(**true) != nominal:
        variants.append(("true", Parameters(**true)))
    rows = []
    for tag, params in variants:
        for column, (name, regularizer) in COLUMNS.items():
            cfg = (build_config(name) if regularizer is None
                   else build_config(name, regularizer=regularizer))
            est = estimate_recording(rec, name, params=params, config=cfg)
            row = {"scenario": rec.metadata["scenario"], "seed": rec.metadata["seed"],
                   "recording": rec.name, "params": tag, "column": column, "ok": est.ok}
            if est.ok:
                row |= {f"{v}_{k}": est.metrics[v][k] for v in ("P", "Psp")
                        for k in ("smape", "nrmse")}
            rows.append(row)
    return TaskResult(rec.name, "done", "", {"rows": rows})


def _groups(rows):
    g = defaultdict(list)
    for r in rows:
        if r["ok"]:
            g[(r["scenario"], r["params"], r["column"])].append(r)
    return g


def pooled_table(rows) -> list[str]:
    """Markdown: P_sp SMAPE / NRMSE per scenario and column, mean over every recording."""
    g = _groups(rows)
    lines = ["| scenario | " + " | ".join(COLUMNS) + " | n |",
             "|---|" + "---|" * (len(COLUMNS) + 1)]
    for sc, tag in sorted({(k[0], k[1]) for k in g}):
        cells = []
        for col in COLUMNS:
            rs = g[(sc, tag, col)]
            cells.append(f"{np.mean([r['Psp_smape'] for r in rs]):.4f} / "
                         f"{np.mean([r['Psp_nrmse'] for r in rs]):.4f}" if rs else "-")
        label = sc if sc != "mismatch" else f"mismatch, {tag} params"
        lines.append(f"| {label} | " + " | ".join(cells) +
                     f" | {len(g[(sc, tag, 'ocp, tv2+tv')])} |")
    return lines


def per_seed(groups, sc, column, key, tag="nominal") -> dict[int, float]:
    """{seed: mean of ``key``} over one (scenario, parameters, column) group of ``_groups``."""
    d = defaultdict(list)
    for r in groups[(sc, tag, column)]:
        d[r["seed"]].append(r[key])
    return {s: float(np.mean(v)) for s, v in sorted(d.items())}


def summary_lines(rows) -> list[str]:
    """Per-seed ranges of the issue's criteria and the paired default / tv2 ratios."""
    out, g = [], _groups(rows)
    for sc in ("slow", "beats"):
        v = per_seed(g, sc, "ocp, tv2+tv", "Psp_nrmse")
        if v:
            out.append(f"{sc}: OCP P_sp NRMSE per seed {min(v.values()):.4f}-"
                       f"{max(v.values()):.4f}, above 0.012 on {sum(x > 0.012 for x in v.values())}"
                       f" of {len(v)}")
    o = per_seed(g, "fast", "ocp, tv2+tv", "Psp_smape")
    s = per_seed(g, "fast", "static", "Psp_smape")
    if o:
        ratio = [o[k] / s[k] for k in o]
        out.append(f"fast: OCP / static P_sp SMAPE per seed {min(ratio):.2f}-{max(ratio):.2f}, "
                   f"above 0.5 on {sum(x > 0.5 for x in ratio)} of {len(ratio)}")
    for col in ("static", "algebraic", "ocp, tv2+tv"):
        mt = per_seed(g, "mismatch", col, "Psp_smape", "true")
        sl = per_seed(g, "slow", col, "Psp_smape")
        if mt and sl:
            out.append(f"mismatch with the true parameters / slow, {col}: "
                       f"{np.mean(list(mt.values())) / np.mean(list(sl.values())):.3f}")
    by = defaultdict(dict)
    for r in rows:
        if r["ok"] and r["column"].startswith("ocp"):
            by[(r["scenario"], r["recording"], r["params"])][r["column"]] = r["Psp_smape"]
    for sc in sorted({k[0] for k in by}):
        ratio = np.array([v["ocp, tv2+tv"] / v["ocp, tv2"] for k, v in by.items()
                          if k[0] == sc and len(v) == 2])
        if ratio.size:
            out.append(f"paired tv2+tv / tv2, {sc}: mean {ratio.mean():.3f}, median "
                       f"{np.median(ratio):.3f}, worse by > 10 % on {(ratio > 1.1).sum()} of "
                       f"{ratio.size}")
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", default="1400-1409")
    ap.add_argument("--n", type=int, default=4)
    ap.add_argument("--scenarios", default=",".join(SCENARIOS))
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--no-progress", action="store_true")
    args = ap.parse_args(argv)
    start = time.perf_counter()
    seeds = parse_seeds(args.seeds)
    recs = [r for seed in seeds for name in args.scenarios.split(",")
            for r in scenario(name).recordings(args.n, seed)]
    summary = run_batch(recording_task, [(r.name, (r,)) for r in recs], jobs=args.jobs,
                        progress=not args.no_progress, desc="recordings")
    rows = [row for res in summary.results for row in res.info.get("rows", [])]
    print(f"The OCP's regulariser: seeds {args.seeds}, {args.n} recordings per scenario and "
          "seed, 600 s at 5 Hz; P_sp SMAPE / NRMSE, mean over recordings (n: the OCP's)\n")
    print("\n".join(pooled_table(rows)))
    print()
    print("\n".join(summary_lines(rows)))
    failed = [r for r in rows if not r["ok"]]
    for r in failed:
        print(f"failed: {r['column']} on {r['recording']} ({r['params']} parameters)")
    for f in summary.failures:
        print(f"failed: {f.name}: {f.message}")
    print(f"\n{time.perf_counter() - start:.0f} s")
    return rows


if __name__ == "__main__":
    main()
