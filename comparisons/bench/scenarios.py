"""The scenario-suite benchmark: per scenario, every method's default next to its oracle.

    python -m baroinv.comparisons.bench.scenarios [--n 4] [--seed 500] [--duration 600]
        [--scenarios slow,fast,beats,noisy,mismatch,mixed] [--methods static,algebraic,ocp,ukf]
        [--no-oracle] [--jobs 2]

Recordings are drawn fresh from each scenario class (``baroinv.baroreflex.data.synthetic``), 5 Hz,
nominal parameters (``mismatch``: also with the true ones). The table (mean ± std over the
recordings) is what ``baroinv compare`` writes for a scenario folder; see
``comparisons/studies/scenario_study.py`` for the oracle grids.
"""

from __future__ import annotations

import argparse
import time

from baroinv.baroreflex.data.synthetic import SCENARIOS, scenario
from baroinv.baroreflex.model.parameters import Parameters
from baroinv.baroreflex.run.batch import run_batch
from baroinv.comparisons.studies.scenario_study import STUDY_METHODS, aggregate, study_task, table


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=4)
    ap.add_argument("--seed", type=int, default=500)
    ap.add_argument("--duration", type=float, default=600.0)
    ap.add_argument("--scenarios", default=",".join(SCENARIOS))
    ap.add_argument("--methods", default=",".join(STUDY_METHODS))
    ap.add_argument("--no-oracle", action="store_true")
    ap.add_argument("--jobs", type=int, default=2)
    args = ap.parse_args(argv)
    start = time.perf_counter()
    recs = [r for name in args.scenarios.split(",")
            for r in scenario(name, duration_s=args.duration).recordings(args.n, args.seed)]
    tasks = [(f"{m}/{r.name}", (r, m, Parameters(), not args.no_oracle))
             for r in recs for m in args.methods.split(",")]
    summary = run_batch(study_task, tasks, jobs=args.jobs, progress=False, desc="scenarios")
    rows = [row for res in summary.results for row in res.info.get("rows", [])]
    print(f"Scenario suite: {args.n} recordings per scenario, seed {args.seed}, "
          f"{args.duration:g} s at 5 Hz, nominal parameters; mean ± std over recordings\n")
    print("\n".join(table(aggregate(rows))))
    for f in summary.failures:
        print(f"failed: {f.name}: {f.message}")
    print(f"\n{time.perf_counter() - start:.0f} s")
    return rows


if __name__ == "__main__":
    main()
