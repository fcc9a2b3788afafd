"""Commands that write a study report over many estimates: ``compare``, ``cross-eval``,
``validate-bp``, ``phases``, ``stability``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from baroinv.baroreflex.data.recording import read_recording_csv
from baroinv.baroreflex.estimators import registry as methods
from baroinv.baroreflex.run.batch import default_jobs
from baroinv.cli.common import (
    EXIT_FAILED,
    EXIT_OK,
    CLIError,
    add_band_option,
    add_inputs,
    band_level,
    collect_inputs,
    load_config,
    method_config,
    params_from,
    section_config,
)
from baroinv.cli.training import TRANSFER_VIRTUAL_POINTS


def check_weights(path) -> None:
    """Fail once, clearly, before any work (and any output) when a checkpoint (of either
    kind, faithful or amortized) is unusable."""
    from baroinv.neural.checkpoint import CheckpointError
    from baroinv.neural.solve import PIISNESolveConfig
    from baroinv.neural.solve import check_weights as check

    try:
        check(PIISNESolveConfig(weights=str(path)))
    except CheckpointError as err:
        raise CLIError(str(err)) from None


def cmd_validate_bp(args) -> int:
    from baroinv.baroreflex.data.events import events_path, read_events_csv
    from baroinv.comparisons.studies.validate_bp import validate

    config = load_config(args.config)
    recs = []
    for path in collect_inputs(args.inputs):
        rec = read_recording_csv(path)
        if events_path(path).is_file():  # drawn on the recording's figure
            rec.metadata["events"] = read_events_csv(events_path(path))
        recs.append(rec)
    rows = validate(recs, args.out, args.method, args.calibration_window, params_from(config))
    if not rows:
        raise CLIError("no input recording has a measured pressure (column P)")
    print((Path(args.out) / "validation.md").read_text())
    return EXIT_OK


def cmd_phases(args) -> int:
    from baroinv.baroreflex.data.events import events_path, read_events_csv
    from baroinv.baroreflex.run.calibration import Calibration
    from baroinv.baroreflex.run.pipeline import estimate_recording
    from baroinv.comparisons.studies.phases import study

    config = load_config(args.config)
    params = params_from(config)
    cfg = method_config(args.method, config)
    cal = Calibration(args.calibrate, args.calibration_window) if args.calibrate != "none" \
        else None
    items = []
    for path in collect_inputs(args.inputs):
        ev_path = events_path(path)
        if not ev_path.is_file():
            raise CLIError(f"{path}: no {ev_path.name} beside it (protocol events; "
                           "baroinv ingest writes it)")
        rec = read_recording_csv(path)
        est = estimate_recording(rec, args.method, params=params, config=cfg, calibration=cal)
        items.append((rec.name, est, read_events_csv(ev_path)))
    tasks = [t.strip() for t in args.tasks.split(",")] if args.tasks else None
    rest = tuple(r.strip() for r in args.rest.split(","))
    res = study(items, args.out, tasks, rest, method=args.method)
    print((Path(args.out) / "phases.md").read_text())
    return EXIT_FAILED if not res["rows"] else EXIT_OK


def cmd_compare(args) -> int:
    from baroinv.baroreflex.estimators import registry
    from baroinv.comparisons.studies.benchmark import compare, default_methods

    methods = (tuple(m.strip() for m in args.methods.split(",")) if args.methods
               else default_methods())
    unknown = set(methods) - set(registry.names())
    if unknown:
        raise CLIError(f"--methods: unknown method(s) {', '.join(sorted(unknown))}; choose "
                       f"from {', '.join(registry.names())}")
    if args.weights and any(("weights", "weights") in registry.get(m).file_options
                            for m in methods):
        check_weights(args.weights)
    from baroinv.comparisons.studies.scenario_study import attach_manifest

    config = load_config(args.config)
    paths = collect_inputs(args.inputs)
    recs = [read_recording_csv(p) for p in paths]
    attach_manifest(recs, paths)
    res = compare(recs, args.out, methods, weights=args.weights, gains=args.gains,
                  params=params_from(config), jobs=args.jobs, progress=not args.no_progress,
                  force=args.force, calibrate=args.calibrate,
                  calibration_window=args.calibration_window, oracle=not args.no_oracle,
                  band=None if args.band is None else band_level(args.band),
                  tables={registry.get(m).section: config[registry.get(m).section]
                          for m in methods if registry.get(m).section in config})
    report = (Path(args.out) / "report.md").read_text()
    print(report.split("## Figures")[0])
    print(f"report: {Path(args.out) / 'report.md'}")
    return EXIT_FAILED if res["failures"] else EXIT_OK


def cmd_cross_eval(args) -> int:
    from baroinv.comparisons.studies.cross_eval import cross_eval
    from baroinv.neural.train import PIISNEConfig

    config = load_config(args.config)
    params = params_from(config)
    flags = {"use_li_loss": False} if args.ablate_li else {}
    if args.transfer:
        flags["virtual_points"] = TRANSFER_VIRTUAL_POINTS
    cfg = section_config(config, "piisne_train", PIISNEConfig, params=params, **flags)
    recordings = [read_recording_csv(p) for p in collect_inputs(args.inputs)]
    if len(recordings) < 2:
        raise CLIError("cross-eval needs at least two recordings")
    res = cross_eval(recordings, cfg, params, args.out, jobs=args.jobs,
                     progress=not args.no_progress)
    names, sources = res["targets"], res["sources"]
    off = np.array([[t != c for c in sources] for t in names], bool).reshape(len(names), -1)
    for var in ("H", "P", "Psp"):
        M = res["matrices"].get(("nrmse", var))
        if M is None:
            continue
        trained = M[:, : len(sources)]
        keep = off & np.isfinite(trained)
        vals = trained[keep]
        sm = res["matrices"][("smape", var)][:, : len(sources)][keep]
        if vals.size:
            print(f"off-diagonal {var}: NRMSE median {np.median(vals):.4f}, SMAPE mean "
                  f"{np.mean(sm):.4f} +- {np.std(sm):.4f} over {vals.size} pairs")
        for j, ref in enumerate(res["columns"][len(sources):], start=len(sources)):
            col = res["matrices"][("smape", var)][:, j]
            col = col[np.isfinite(col)]
            if col.size:
                print(f"  {ref} (no training on these recordings) {var}: SMAPE mean "
                      f"{np.mean(col):.4f} +- {np.std(col):.4f} over {col.size} recordings")
    if res["failures"]:
        print(f"collapsed (no model): {', '.join(res['failures'])}")
    print(f"{'ablation (no L_ID)' if args.ablate_li else 'cross-eval'}: "
          f"{len(res['sources'])} models, results in {args.out}")
    return EXIT_OK


def cmd_stability(args) -> int:
    import time

    from baroinv.baroreflex.data.atomic import write_text_atomic
    from baroinv.comparisons.studies.stability_study import StudyConfig, run, summary_text

    config = load_config(args.config)
    params = params_from(config)
    study = section_config(config, "stability", StudyConfig)
    start = time.perf_counter()
    summary = run(args.out, study, params, progress=lambda m: print(f"  {m}", flush=True),
                  derive=args.derive_bounds)
    summary["seconds"] = time.perf_counter() - start
    summary["params"] = params.to_dict()
    write_text_atomic(Path(args.out) / "summary.json", json.dumps(summary, indent=2) + "\n")
    print(summary_text(summary))
    print(f"wrote ch_grid.csv, sensitivity.csv, empirical.csv, summary.json and figures to "
          f"{args.out} ({summary['seconds']:.1f} s)")
    return EXIT_OK




def add_validate_bp(sub, shared) -> None:
    """``baroinv validate-bp``"""
    p = sub.add_parser("validate-bp", parents=[shared["figures"]],
                       help="P_hat against measured MAP, with calibration",
                       description="Calibrate H0 and DeltaV on the first seconds of measured "
                       "MAP (or 3 cuff-like readings) and score P_hat on the rest, next to "
                       "the nominal result and a constant predictor.")
    p.add_argument("inputs", nargs="+", metavar="INPUT", help="recording CSVs with column P")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--method", choices=["algebraic", "ocp"], default="ocp")
    p.add_argument("--calibration-window", type=float, default=60.0, help="seconds")
    p.add_argument("--config", help="TOML file with [params]")
    p.set_defaults(func=cmd_validate_bp, out_kind="dir")


def add_phases(sub, shared) -> None:
    """``baroinv phases``"""
    p = sub.add_parser("phases", parents=[shared["figures"]],
                       help="P_sp per protocol phase across subjects, paired tests",
                       description="Estimate each recording, take the median P_sp (and H) "
                       "of every phase given by its <name>.events.csv ('<phase> start' / "
                       "'<phase> end'), and compare each task with the subject's rest phases "
                       "(Wilcoxon signed-rank, Holm). Writes phases.csv, stats.csv, phases.md "
                       "and phases.png.")
    add_inputs(p, "recording CSVs (with <name>.events.csv beside them) or folders")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--method", choices=methods.names(), default="algebraic")
    p.add_argument("--tasks", help="comma-separated task phases (default: every phase that "
                   "is not rest)")
    p.add_argument("--rest", default="Relax", help="comma-separated label prefixes of the rest "
                   "phases (default Relax)")
    p.add_argument("--calibrate", choices=["none", "rest"], default="none",
                   help="per-recording H0 from the resting heart rate of the first "
                   "--calibration-window seconds")
    p.add_argument("--calibration-window", type=float, default=60.0, help="seconds (60)")
    p.add_argument("--config", help="TOML file ([params] and a table named after the method)")
    p.set_defaults(func=cmd_phases)


def add_compare(sub, shared) -> None:
    """``baroinv compare``"""
    p = sub.add_parser("compare", parents=[shared["progress"], shared["figures"]],
                       help="every estimator on the same recordings, one report",
                       description="Run the chosen estimators on every input and write "
                       "metrics.csv, metrics.json, report.md and figures.")
    add_inputs(p)
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--methods", default=None,
                   help="comma-separated registered methods (default: all of them but "
                   "piisne_no_li, the L_ID ablation); [<method>] tables of --config apply")
    p.add_argument("--no-oracle", action="store_true",
                   help="skip the per-scenario oracle grids (scenario folders)")
    add_band_option(p)
    p.add_argument("--weights", metavar="MODEL.pt",
                   help="PIISNE checkpoint (default: train within each recording)")
    p.add_argument("--gains", metavar="GAINS.json",
                   help="SMO gains (default: calibrate on the inputs)")
    p.add_argument("--config", help="TOML file with [params]")
    p.add_argument("--jobs", type=int, default=default_jobs(),
                   help="parallel processes (0: in this process, one after another)")
    p.add_argument("--force", action="store_true", help="recompute cached estimates")
    p.add_argument("--calibrate", action="store_true", help="calibrate H0, DeltaV per "
                   "recording (from measured P where present, else the resting heart rate)")
    p.add_argument("--calibration-window", type=float, default=60.0, help="seconds (60)")
    p.set_defaults(func=cmd_compare, out_kind="dir")


def add_cross_eval(sub, shared) -> None:
    """``baroinv cross-eval``"""
    p = sub.add_parser("cross-eval",
                       parents=[shared["jobs"], shared["progress"], shared["figures"]],
                       help="train one PIISNE per recording, test on all",
                       description="Cross-subject study: one model per recording (source), "
                       "evaluated on every recording (target); matrices, heatmaps, violins, "
                       "best/worst off-diagonal cases.")
    add_inputs(p)
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--config", help="TOML file ([params], [piisne_train])")
    p.add_argument("--ablate-li", action="store_true", help="train without L_ID (ablation)")
    p.add_argument("--transfer", action="store_true", help="train with virtual points "
                   "(see baroinv train --help)")
    p.set_defaults(func=cmd_cross_eval, out_kind="dir")


def add_stability(sub, shared) -> None:
    """``baroinv stability``"""
    p = sub.add_parser("stability", parents=[shared["figures"]],
                       help="stability constant C_H: sweep, sensitivity, check",
                       description="Evaluate the paper's stability constant C_H over "
                       "(eps_sat, eps_deg), its sensitivity to the fixed bounds, a Monte Carlo "
                       "envelope, and an empirical check on simulated trajectory pairs.")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--config", help="TOML file ([params], [stability], [stability.bounds])")
    p.add_argument("--derive-bounds", action="store_true",
                   help="re-derive the reference margins from 50 simulated recordings (~1 min)")
    p.set_defaults(func=cmd_stability, out_kind="dir")
