"""``baroinv solve``: recordings through one registered estimator into result files."""

from __future__ import annotations

from dataclasses import asdict
from pathlib import Path

from baroinv.baroreflex.config import has_setting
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

#: the config class of the methods whose checkpoint is checked before the batch
PIISNE_CONFIG = "baroinv.neural.solve:PIISNESolveConfig"


def file_options() -> dict[str, list[str]]:
    """``--<option> FILE`` of every registered method's ``file_options`` -> the methods that
    read it."""
    out: dict[str, list[str]] = {}
    for m in methods.all_methods():
        for option, _ in m.file_options:
            out.setdefault(option, []).append(m.name)
    return out


def cmd_solve(args) -> int:
    config = load_config(args.config)
    params = params_from(config)
    m = methods.get(args.method)
    files = {}
    for option, readers in file_options().items():
        path = getattr(args, option, None)
        if path and args.method not in readers:
            raise CLIError(f"--{option} is for --method {' or '.join(readers)}")
        if path:
            files[option] = str(Path(path).resolve())
    flags = {}
    if args.verbose:
        if not has_setting(m.config_class, "verbose"):
            raise CLIError(f"--verbose: method {args.method} has no solver log")
        flags["verbose"] = True
    if args.band is not None and not has_setting(m.config_class, "level"):
        raise CLIError(f"--band: method {args.method} computes no credible band")
    band = None if args.band is None else band_level(args.band)
    cfg = method_config(args.method, config, params, files=files, band=band, **flags)
    if m.config_target == PIISNE_CONFIG:
        _check_piisne_weights(cfg, params, calibrated=args.calibrate != "none"
                              or bool(args.bp_calibration))
    method_table = asdict(cfg)  # plain data for the workers, checked again there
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


def _check_piisne_weights(cfg, params: Parameters, calibrated: bool) -> None:
    """Load the checkpoint once (the shipped amortized one without --weights) and refuse,
    before the batch, [params] outside an amortized network's training prior."""
    from baroinv.neural.checkpoint import CheckpointError
    from baroinv.neural.solve import check_weights, load_cached, weights_path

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
                   help="parallel processes (default: all cores; 0: in this process, one "
                   "after another)")
    p.add_argument("--force", action="store_true", help="redo recordings that have results")
    p.add_argument("--plot", action="store_true", help="also write <name>.png")
    p.add_argument("--verbose", action="store_true", help="show the solver's log (ocp)")
    add_band_option(p)
    fields = {o: f for m in methods.all_methods() for o, f in m.file_options}
    for option, readers in file_options().items():  # from the methods' registry records
        p.add_argument(f"--{option}", metavar="FILE",
                       help=f"sets {fields[option]} of --method {' or '.join(readers)} "
                       f"([<method>] {fields[option]} in --config)")
    p.add_argument("--calibrate", choices=["none", "rest", "bp"], default="none",
                   help="per-recording H0/DeltaV: 'bp' from the measured P of the first "
                   "--calibration-window seconds, 'rest' from the resting heart rate")
    p.add_argument("--bp-calibration", metavar="FILE",
                   help="cuff readings (CSV t,P) to calibrate H0 and DeltaV with")
    p.add_argument("--calibration-window", type=float, default=60.0, help="seconds (60)")
    p.add_argument("--dask-scheduler", metavar="ADDRESS",
                   help="run the batch on a dask.distributed cluster (e.g. tcp://host:8786)")
    p.set_defaults(func=cmd_solve, out_kind="dir")
