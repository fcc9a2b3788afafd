"""``baroinv solve``: recordings through one registered estimator into result files."""

from __future__ import annotations

from pathlib import Path

from baroinv.baroreflex.config import from_mapping, has_setting, table_with
from baroinv.baroreflex.estimators import registry as methods
from baroinv.baroreflex.model.parameters import Parameters
from baroinv.baroreflex.run.batch import default_jobs, run_batch
from baroinv.baroreflex.run.pipeline import solve_file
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
)


def cmd_solve(args) -> int:

    config = load_config(args.config)
    params = params_from(config)
    section = methods.get(args.method).section
    method_table = dict(config.get(section, {}))
    if args.weights:
        if args.method != "piisne":
            raise CLIError("--weights is for --method piisne")
        method_table["weights"] = str(Path(args.weights).resolve())
    if args.gains:
        if args.method != "smo":
            raise CLIError("--gains is for --method smo")
        method_table["gains_file"] = str(Path(args.gains).resolve())
    if args.method == "piisne":
        _check_piisne_weights(method_table, params, calibrated=args.calibrate != "none"
                              or bool(args.bp_calibration))
    if args.verbose:
        cls = methods.get(args.method).config_class
        if not has_setting(cls, "verbose"):
            raise CLIError(f"--verbose: method {args.method} has no solver log")
        method_table = table_with(cls, method_table, verbose=True)
    if args.band is not None:
        cls = methods.get(args.method).config_class
        if not has_setting(cls, "level"):
            raise CLIError(f"--band: method {args.method} computes no credible band")
        method_table = table_with(cls, method_table, level=band_level(args.band))
    method_config(args.method, {section: method_table}, params)  # before any work starts
    paths = collect_inputs(args.inputs)
    calibration = None
    if args.calibrate != "none" or args.bp_calibration:
        calibration = {"mode": "bp" if args.bp_calibration else args.calibrate,
                       "window_s": args.calibration_window, "cuff": args.bp_calibration}
    tasks = [
        (p.stem, (str(p), args.method, args.out, params.to_dict(), method_table,
                  args.force, args.plot, calibration, args.format))
        for p in paths
    ]
    jobs = 1 if args.verbose else args.jobs  # interleaved solver logs would be unreadable
    summary = run_batch(solve_file, tasks, jobs=jobs, scheduler=args.dask_scheduler,
                        progress=not args.no_progress, desc=f"solve ({args.method})")
    if len(tasks) == 1 and summary.failures:
        raise CLIError(summary.failures[0].message)
    print(summary.text())
    print(f"results in {args.out}")
    return EXIT_FAILED if summary.failures else EXIT_OK


def _check_piisne_weights(method_table: dict, params: Parameters, calibrated: bool) -> None:
    """Load the checkpoint once (the shipped amortized one without --weights) and refuse,
    before the batch, [params] outside an amortized network's training prior."""
    from baroinv.neural.checkpoint import CheckpointError
    from baroinv.neural.solve import PIISNESolveConfig, check_weights, load_cached, weights_path

    cfg = from_mapping(PIISNESolveConfig, method_table, "[piisne] ")
    try:
        kind = check_weights(cfg)
    except CheckpointError as err:
        raise CLIError(str(err)) from None
    if kind == "amortized" and not calibrated:
        try:
            load_cached(weights_path(cfg), cfg.device).prior.check(params, "[params]: ")
        except ValueError as err:
            raise CLIError(str(err)) from None




def add_solve(sub, shared) -> None:
    """``baroinv solve``"""
    p = sub.add_parser("solve", parents=[shared["progress"], shared["figures"]],
                       help="reconstruct P and P_sp for recordings",
                       description="Write <name>.csv (t,H,P,Psp,s,Y,D,flags) and <name>.json "
                       "(diagnostics, metrics) for every input recording.")
    add_inputs(p)
    p.add_argument("--method", choices=methods.names(), default="algebraic",
                   help="; ".join(f"{m.name}: {m.summary}" for m in methods.all_methods()))
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--config", help="TOML file ([params] and a table named after the method)")
    p.add_argument("--jobs", type=int, default=default_jobs(),
                   help="parallel processes (default: all cores)")
    p.add_argument("--force", action="store_true", help="redo recordings that have results")
    p.add_argument("--plot", action="store_true", help="also write <name>.png")
    p.add_argument("--verbose", action="store_true", help="show the solver's log (ocp)")
    add_band_option(p)
    p.add_argument("--weights", metavar="MODEL.pt",
                   help="PIISNE checkpoint, faithful or amortized (piisne; default: the "
                        "amortized network shipped with baroinv)")
    p.add_argument("--gains", metavar="GAINS.json", help="SMO gains (smo; smo-calibrate)")
    p.add_argument("--calibrate", choices=["none", "rest", "bp"], default="none",
                   help="per-recording H0/DeltaV: 'bp' from the measured P of the first "
                   "--calibration-window seconds, 'rest' from the resting heart rate")
    p.add_argument("--bp-calibration", metavar="FILE",
                   help="cuff readings (CSV t,P) to calibrate H0 and DeltaV with")
    p.add_argument("--calibration-window", type=float, default=60.0, help="seconds (60)")
    p.add_argument("--dask-scheduler", metavar="ADDRESS",
                   help="run the batch on a dask.distributed cluster (e.g. tcp://host:8786)")
    p.set_defaults(func=cmd_solve, out_kind="dir")
