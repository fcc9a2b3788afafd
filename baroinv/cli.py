"""The ``baroinv`` command line: parse, call, write. Every command has ``--help``."""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
from dataclasses import asdict
from pathlib import Path

import numpy as np

from baroinv import __version__
from baroinv.baroreflex.config import (
    ConfigError,
    check_sections,
    from_mapping,
    has_setting,
    load_toml,
    table_with,
)
from baroinv.baroreflex.data.recording import RecordingError, read_recording_csv
from baroinv.baroreflex.estimators import registry as methods
from baroinv.baroreflex.model.parameters import Parameters
from baroinv.baroreflex.run.batch import (
    BatchError,
    default_jobs,
    interrupt_on_sigterm,
    run_batch,
)
from baroinv.baroreflex.run.pipeline import solve_file

EXIT_OK, EXIT_FAILED, EXIT_INTERRUPTED = 0, 1, 130


class CLIError(Exception):
    """A user-facing error: printed as one line, exit status 1."""


# ----------------------------------------------------------------------------- inputs


def collect_inputs(inputs: list[str]) -> list[Path]:
    """Files as given, folders expanded to their ``*.csv`` (sorted; hidden files and the
    ``<name>.events.csv`` beside a recording skipped)."""
    paths: list[Path] = []
    for item in inputs:
        p = Path(item)
        if p.is_dir():
            found = sorted(f for f in p.glob("*.csv") if not f.name.startswith(".")
                           and not f.name.endswith(".events.csv"))
            if not found:
                raise CLIError(f"{p}: folder holds no .csv recordings")
            paths += found
        elif p.name.endswith(".events.csv"):
            continue  # a recording's events (e.g. from a shell glob), not a recording
        elif p.exists():
            paths.append(p)
        else:
            raise CLIError(f"{p}: no such file or folder")
    seen: dict[str, Path] = {}
    for p in paths:
        if p.stem in seen and seen[p.stem] != p:
            raise CLIError(f"{p}: same name as {seen[p.stem]}; outputs would collide")
        seen[p.stem] = p
    return paths


#: Sections a config file may hold beside each registered method's own (each command reads
#: the ones it needs).
CONFIG_SECTIONS = ("params", "piisne_train", "amortized_train", "stability")


def config_sections() -> tuple[str, ...]:
    return (*CONFIG_SECTIONS, *(m.section for m in methods.all_methods()))


def load_config(path: str | None) -> dict:
    if not path:
        return {}
    config = load_toml(path)
    check_sections(config, config_sections(), path)
    return config


def params_from(config: dict) -> Parameters:
    return from_mapping(Parameters, config.get("params", {}), "[params] ")


def method_config(method: str, config: dict, params: Parameters | None = None):
    """The method's typed config; with ``params``, also refused when A_stab is empty."""
    m = methods.get(method)
    cls, section = m.config_class, m.section
    cfg = from_mapping(cls, config.get(section, {}), f"[{section}] ")
    if params is not None:
        check_margins(cfg, params, f"[{section}] ")
    return cfg


def check_margins(cfg, params: Parameters, where: str) -> None:
    from baroinv.baroreflex.model.left_inverse import empty_A_stab_problems

    problems = empty_A_stab_problems(cfg, params)
    if problems:
        raise ConfigError(f"{where}{problems[0]}")


# ----------------------------------------------------------------------------- simulate


def cmd_simulate(args) -> int:
    from tqdm import tqdm

    from baroinv.baroreflex.data.atomic import write_text_atomic
    from baroinv.baroreflex.data.recording import write_recording_csv
    from baroinv.baroreflex.data.synthetic import SyntheticConfig, generate, scenario

    config = load_config(args.config)
    params = params_from(config)
    given = {k: v for k, v in (("duration_s", args.duration), ("fs_hz", args.fs),
                               ("noise_bpm", args.noise_bpm)) if v is not None}
    try:
        if args.scenario:
            if args.beats or args.ectopic_rate:
                raise ValueError("--beats/--ectopic-rate are part of a --scenario's definition")
            syn = scenario(args.scenario, **given)
        else:
            syn = SyntheticConfig(**{"duration_s": 1000.0, "fs_hz": 10.0, **given},
                                  beats=args.beats, ectopic_rate=args.ectopic_rate)
    except ValueError as err:
        raise CLIError(str(err)) from None
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    entries = []
    with tqdm(total=args.n, desc="simulate", unit="rec", disable=args.no_progress,
              bar_format="{l_bar}{bar}| {n:.1f}/{total} [{elapsed}<{remaining}]") as bar:
        recs = (syn.recordings(args.n, args.seed, params, progress=bar.update) if args.scenario
                else generate(args.n, args.seed, syn, params, progress=bar.update))
        for rec in recs:
            write_recording_csv(rec, out / f"{rec.name}.csv")
            entries.append({"name": rec.name, **rec.metadata})
    manifest = {
        "generator": "baroinv.baroreflex.data.synthetic",
        "scenario": args.scenario,
        "n": args.n,
        "seed": args.seed,
        "settings": syn.to_dict(),
        "params": params.to_dict(),
        "recordings": entries,
    }
    write_text_atomic(out / "manifest.json", json.dumps(manifest, indent=2) + "\n")
    print(f"wrote {args.n} recordings and manifest.json to {out}")
    return EXIT_OK


# ----------------------------------------------------------------------------- check


def cmd_check(args) -> int:
    from baroinv.baroreflex.estimators.preprocess import filter_heart_rate
    from baroinv.baroreflex.model.left_inverse import admissibility_report
    from baroinv.baroreflex.run.segments import MIN_SEGMENT_SAMPLES, split_at_gaps

    config = load_config(args.config)
    params = params_from(config)
    cfg = method_config("algebraic", config, params)
    failures = []
    for path in collect_inputs(args.inputs):
        try:
            rec = read_recording_csv(path)
        except RecordingError as err:
            failures.append(str(err))
            continue
        print(f"{path} ({len(rec)} samples, {rec.duration:.1f} s at {rec.sampling_rate:.3g} Hz, "
              f"H {rec.H.min():.1f}-{rec.H.max():.1f} bpm)")
        ranges = split_at_gaps(rec)
        for a, b in ranges:  # gaps are never interpolated over: one report per segment
            indent = "  " if len(ranges) == 1 else "    "
            if len(ranges) > 1:
                print(f"  segment t = {rec.t[a]:g}-{rec.t[b - 1]:g} s ({b - a} samples)")
            if b - a < MIN_SEGMENT_SAMPLES:
                print(f"{indent}too short to estimate (< {MIN_SEGMENT_SAMPLES} samples)")
                continue
            f = filter_heart_rate(rec.slice(a, b), cfg.preprocess)
            report = admissibility_report(f.t, f.H, f.dH, params, cfg.margins)
            print(indent + report.summary().replace("\n", "\n" + indent))
    if failures:
        print(f"\n{len(failures)} unreadable recording(s):", file=sys.stderr)
        for msg in failures:
            print(f"  {msg}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


# ----------------------------------------------------------------------------- solve


def check_weights(path) -> None:
    """Fail once, clearly, before any work (and any output) when a checkpoint is unusable."""
    from baroinv.neural.checkpoint import CheckpointError, load_checkpoint

    try:
        load_checkpoint(path)
    except CheckpointError as err:
        raise CLIError(str(err)) from None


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


# ----------------------------------------------------------------------------- ingest


def cmd_ingest(args) -> int:
    for s in args.sources:
        if not Path(s).exists():
            raise CLIError(f"{s}: no such file or folder")
    from baroinv.baroreflex.data.readers import list_sources
    from baroinv.baroreflex.data.readers.table import parse_column_mapping
    from baroinv.baroreflex.run.ingest import ingest_file, report_table

    try:
        columns = parse_column_mapping(args.columns)
    except ValueError as err:
        raise CLIError(str(err)) from None
    Path(args.out).mkdir(parents=True, exist_ok=True)
    files = [str(f) for s in args.sources for f in list_sources(s)]
    tasks = [(Path(f).name, (f, args.out, args.fs, columns, args.empatica_source))
             for f in files]
    summary = run_batch(ingest_file, tasks, jobs=args.jobs, progress=not args.no_progress,
                        desc="ingest")
    print(report_table([r for res in summary.results for r in res.info.get("reports", [])]))
    print(summary.text())
    return EXIT_FAILED if summary.failures else EXIT_OK


# ----------------------------------------------------------------------------- validate-bp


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


# ----------------------------------------------------------------------------- phases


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


# ----------------------------------------------------------------------------- smo, compare


def cmd_smo_calibrate(args) -> int:
    from baroinv.baroreflex.estimators.smo import calibrate_gains, save_gains

    config = load_config(args.config)
    recs = [read_recording_csv(p) for p in collect_inputs(args.inputs)]
    gains, info = calibrate_gains(recs, params_from(config), maxiter=args.maxiter,
                                  progress=lambda k, n: print(f"  generation {k}/{n}",
                                                              flush=True))
    save_gains(args.out, gains, info)
    print(f"gains {gains.to_dict()}; mean H NRMSE {info['objective_mean_H_nrmse']:.4f} over "
          f"{len(recs)} recordings ({info['seconds']:.1f} s); wrote {args.out}")
    return EXIT_OK


def band_level(value: float) -> float:
    """``--band LEVEL``: the central band's probability, 0 for no band."""
    if not 0.0 <= value < 1.0:
        raise CLIError(f"--band: the level must be in [0, 1) (0 turns bands off), got {value:g}")
    return float(value)


def _band_option(p) -> None:
    p.add_argument("--band", type=float, metavar="LEVEL",
                   help="central credible band of P and P_sp written as P_lo,P_hi,Psp_lo,"
                   "Psp_hi (ocp; default 0.9, 0 turns it off)")


def cmd_compare(args) -> int:
    from baroinv.comparisons.studies.benchmark import ABLATION, METHODS, compare

    methods = tuple(m.strip() for m in args.methods.split(","))
    unknown = set(methods) - set(METHODS) - {ABLATION}
    if unknown:
        raise CLIError(f"--methods: unknown method(s) {', '.join(sorted(unknown))}")
    if args.weights and "piisne" in methods:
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
                  band=None if args.band is None else band_level(args.band))
    report = (Path(args.out) / "report.md").read_text()
    print(report.split("## Figures")[0])
    print(f"report: {Path(args.out) / 'report.md'}")
    return EXIT_FAILED if res["failures"] else EXIT_OK


# ----------------------------------------------------------------------------- train


def cmd_train(args) -> int:
    from baroinv.neural.estimator import PIISNE
    from baroinv.neural.train import PIISNEConfig, TrainingCollapsed

    config = load_config(args.config)
    params = params_from(config)
    table = dict(config.get("piisne_train", {}))
    if args.recipe == "paper":
        base = PIISNEConfig.paper()
        cfg = from_mapping(PIISNEConfig, {**_plain(base), **table}, "[piisne_train] ")
    else:
        cfg = from_mapping(PIISNEConfig, table, "[piisne_train] ")
    if args.seed is not None:
        cfg = from_mapping(PIISNEConfig, {**_plain(cfg), "seed": args.seed})
    if args.no_li:
        cfg = from_mapping(PIISNEConfig, {**_plain(cfg), "use_li_loss": False})
    if args.transfer:
        cfg = from_mapping(PIISNEConfig, {**_plain(cfg), "virtual_points": 2000})
    check_margins(cfg, params, "[piisne_train] ")
    recordings = [read_recording_csv(p) for p in collect_inputs(args.inputs)]
    model = PIISNE(cfg, params)
    try:
        model.fit(recordings, progress=not args.no_progress)
    except TrainingCollapsed as err:
        raise CLIError(f"{err}; no checkpoint written") from None
    model.save(args.out)
    info = model.info
    print(f"trained on {info['n_train']} samples ({len(recordings)} recording(s)) in "
          f"{info['seconds']:.1f} s on {info['device']}; best validation monitor "
          f"{info['best_monitor']:.4g} at step {info['best_step']}")
    for rec in recordings:
        if rec.P is None and rec.Psp is None or len(rec) <= cfg.train_samples + 20:
            continue
        held = rec.slice(cfg.train_samples, len(rec))
        m = model.estimate(held).metrics
        print(f"  held-out {rec.name}: " + ", ".join(
            f"{v} SMAPE {m[v]['smape']:.4f} NRMSE {m[v]['nrmse']:.4f}" for v in m))
    print(f"wrote {args.out}")
    return EXIT_OK


def cmd_train_amortized(args) -> int:
    from dataclasses import replace

    from baroinv.neural.amortized import AmortizedPIISNE
    from baroinv.neural.windowed_train import AmortizedConfig, train_amortized

    config = load_config(args.config)
    cfg = from_mapping(AmortizedConfig, dict(config.get("amortized_train", {})),
                       "[amortized_train] ")
    changes = {"seed": args.seed} if args.device is None else \
        {"seed": args.seed, "device": args.device}
    cfg = replace(cfg, **changes)
    try:
        net, info = train_amortized(cfg, progress=not args.no_progress)
    except ValueError as err:
        raise CLIError(str(err)) from None
    model = AmortizedPIISNE(net, cfg.data.prior, cfg.to_dict(), info)
    model.save(args.out)
    print(f"trained on {info['n_train_recordings']} simulated recordings in "
          f"{info['seconds']:.0f} s ({info['simulation_seconds']:.0f} s simulating) on "
          f"{info['device']}, {info['threads']} thread(s); best validation L_sup "
          f"{info['best_val_sup']:.4g} at step {info['best_step']}")
    print(f"wrote {args.out}")
    return EXIT_OK


def _plain(cfg) -> dict:
    """A config dataclass as nested plain data (for from_mapping)."""
    return asdict(cfg)


# ----------------------------------------------------------------------------- cross-eval


def cmd_cross_eval(args) -> int:
    from baroinv.comparisons.studies.cross_eval import cross_eval
    from baroinv.neural.train import PIISNEConfig

    config = load_config(args.config)
    params = params_from(config)
    cfg = from_mapping(PIISNEConfig, dict(config.get("piisne_train", {})), "[piisne_train] ")
    if args.ablate_li:
        cfg = from_mapping(PIISNEConfig, {**_plain(cfg), "use_li_loss": False})
    if args.transfer:
        cfg = from_mapping(PIISNEConfig, {**_plain(cfg), "virtual_points": 2000})
    check_margins(cfg, params, "[piisne_train] ")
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


# ----------------------------------------------------------------------------- stability


def cmd_stability(args) -> int:
    import time

    from baroinv.baroreflex.data.atomic import write_text_atomic
    from baroinv.baroreflex.model.stability import Bounds
    from baroinv.comparisons.studies.stability_study import StudyConfig, run, summary_text

    config = load_config(args.config)
    params = params_from(config)
    table = dict(config.get("stability", {}))
    bounds = from_mapping(Bounds, table.pop("bounds", {}), "[stability.bounds] ")
    study = from_mapping(StudyConfig, table, "[stability] ")
    study = StudyConfig(**{**study.__dict__, "bounds": bounds})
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


# ----------------------------------------------------------------------------- parser


def _inputs(p, help_text: str = "recording CSVs or folders"):
    p.add_argument("inputs", nargs="+", metavar="INPUT", help=help_text)


def _parent_parsers() -> dict[str, argparse.ArgumentParser]:
    """Options shared by several commands, defined once (argparse parents)."""
    from baroinv.baroreflex.run.plotting import FORMATS

    progress = argparse.ArgumentParser(add_help=False)
    progress.add_argument("--no-progress", action="store_true", help="hide the progress bar")
    jobs = argparse.ArgumentParser(add_help=False)
    jobs.add_argument("--jobs", type=int, default=default_jobs(),
                      help="parallel worker processes (default: all cores)")
    figures = argparse.ArgumentParser(add_help=False)
    figures.add_argument("--format", choices=FORMATS, default=None,
                         help="figure format (default png)")
    return {"progress": progress, "jobs": jobs, "figures": figures}


def _scenario_names() -> dict[str, str]:
    from baroinv.baroreflex.data.synthetic import SCENARIOS

    return {name: f"{name}: {cls.summary}".replace("%", "%%") for name, cls in SCENARIOS.items()}


def build_parser() -> argparse.ArgumentParser:

    ap = argparse.ArgumentParser(
        prog="baroinv",
        description="Reconstruct arterial pressure P(t) and the baroreflex set-point "
        "P_sp(t) from a heart-rate recording.",
    )
    ap.add_argument("--version", action="version", version=f"baroinv {__version__}")
    sub = ap.add_subparsers(dest="command", required=True, metavar="COMMAND")
    shared = _parent_parsers()

    p = sub.add_parser("simulate", parents=[shared["progress"]],
                       help="write the synthetic dataset (paper VIII.C)",
                       description="Simulate recordings driven by random P_sp envelopes and "
                       "write one CSV (t,H,P,Psp) per recording plus manifest.json.")
    p.add_argument("--n", type=int, default=500, help="number of recordings (paper: 500)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--scenario", choices=list(_scenario_names()),
                   help="a scenario class (baroinv.baroreflex.data.synthetic) instead of the "
                   "paper's "
                   "generator: " + "; ".join(_scenario_names().values()))
    p.add_argument("--duration", type=float, help="seconds (default 1000; scenarios 600)")
    p.add_argument("--fs", type=float, help="output rate in Hz (default 10; scenarios 5)")
    p.add_argument("--noise-bpm", type=float,
                   help="white noise on H, bpm (default 0; scenarios: their own)")
    p.add_argument("--beats", action="store_true",
                   help="form H from beat times (sample-and-hold of 60/RR)")
    p.add_argument("--ectopic-rate", type=float, default=0.0,
                   help="fraction of beats with a 15-30 bpm ectopic spike")
    p.add_argument("--config", help="TOML file with a [params] table")
    p.set_defaults(func=cmd_simulate, out_kind="dir")

    p = sub.add_parser("check", help="print the left-invertibility report of recordings",
                       description="For each recording: fractions of samples violating C_LI "
                       "and A_stab, the longest violating run, and the reachable H band.")
    _inputs(p)
    p.add_argument("--config", help="TOML file ([params], [algebraic.preprocess], "
                   "[algebraic.margins])")
    p.set_defaults(func=cmd_check)

    p = sub.add_parser("solve", parents=[shared["progress"], shared["figures"]],
                       help="reconstruct P and P_sp for recordings",
                       description="Write <name>.csv (t,H,P,Psp,s,Y,D,flags) and <name>.json "
                       "(diagnostics, metrics) for every input recording.")
    _inputs(p)
    p.add_argument("--method", choices=methods.names(), default="algebraic",
                   help="; ".join(f"{m.name}: {m.summary}" for m in methods.all_methods()))
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--config", help="TOML file ([params] and a table named after the method)")
    p.add_argument("--jobs", type=int, default=default_jobs(),
                   help="parallel processes (default: all cores)")
    p.add_argument("--force", action="store_true", help="redo recordings that have results")
    p.add_argument("--plot", action="store_true", help="also write <name>.png")
    p.add_argument("--verbose", action="store_true", help="show the solver's log (ocp)")
    _band_option(p)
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

    p = sub.add_parser("ingest", parents=[shared["jobs"], shared["progress"]],
                       help="turn real recordings into recording CSVs",
                       description="Read LabChart/CRSIDLab MATLAB files, WFDB annotations, "
                       "EDF/BDF, Empatica exports and beat/RR tables (Polar, Kubios, Elite "
                       "HRV); detect R peaks, reject ectopic beats, compute heart rate and "
                       "beat-to-beat MAP on a uniform grid (gaps kept as gaps); "
                       "write DIR/<name>.csv, DIR/<name>.ingest.json (what was dropped, start "
                       "time, offset) and DIR/<name>.events.csv (protocol events).")
    p.add_argument("sources", nargs="+", metavar="SOURCE", help="files or folders")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--fs", type=float, default=5.0, help="output rate in Hz (default 5)")
    p.add_argument("--columns", metavar="MAP", help="column mapping for beat/RR/HR tables, "
                   "e.g. t=time,rr=RR_ms (keys: beat, rr, rr_ms, rr_s, t, h)")
    p.add_argument("--empatica-source", choices=["hr", "ibi"], default="hr",
                   help="Empatica folders: H from HR.csv (default) or from IBI.csv's beats")
    p.set_defaults(func=cmd_ingest, out_kind="dir")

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

    p = sub.add_parser("phases", parents=[shared["figures"]],
                       help="P_sp per protocol phase across subjects, paired tests",
                       description="Estimate each recording, take the median P_sp (and H) "
                       "of every phase given by its <name>.events.csv ('<phase> start' / "
                       "'<phase> end'), and compare each task with the subject's rest phases "
                       "(Wilcoxon signed-rank, Holm). Writes phases.csv, stats.csv, phases.md "
                       "and phases.png.")
    _inputs(p, "recording CSVs (with <name>.events.csv beside them) or folders")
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

    p = sub.add_parser("smo-calibrate", help="calibrate the sliding-mode observer's gains",
                       description="One set of SMO gains for all inputs, by bounded global "
                       "optimisation (differential evolution) of the mean H NRMSE.")
    _inputs(p)
    p.add_argument("--out", required=True, metavar="GAINS.json")
    p.add_argument("--maxiter", type=int, default=30, help="generations (default 30)")
    p.add_argument("--config", help="TOML file with [params]")
    p.set_defaults(func=cmd_smo_calibrate, out_kind="file")

    p = sub.add_parser("compare", parents=[shared["progress"], shared["figures"]],
                       help="every estimator on the same recordings, one report",
                       description="Run the chosen estimators on every input and write "
                       "metrics.csv, metrics.json, report.md and figures.")
    _inputs(p)
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--methods", default="algebraic,ocp,piisne,smo,static,ukf,wiener",
                   help="comma-separated; add piisne_no_li for the L_ID ablation section")
    p.add_argument("--no-oracle", action="store_true",
                   help="skip the per-scenario oracle grids (scenario folders)")
    _band_option(p)
    p.add_argument("--weights", metavar="MODEL.pt",
                   help="PIISNE checkpoint (default: train within each recording)")
    p.add_argument("--gains", metavar="GAINS.json",
                   help="SMO gains (default: calibrate on the inputs)")
    p.add_argument("--config", help="TOML file with [params]")
    p.add_argument("--jobs", type=int, default=default_jobs(), help="parallel processes")
    p.add_argument("--force", action="store_true", help="recompute cached estimates")
    p.add_argument("--calibrate", action="store_true", help="calibrate H0, DeltaV per "
                   "recording (from measured P where present, else the resting heart rate)")
    p.add_argument("--calibration-window", type=float, default=60.0, help="seconds (60)")
    p.set_defaults(func=cmd_compare, out_kind="dir")

    p = sub.add_parser("train", parents=[shared["progress"]],
                       help="train the PIISNE neural estimator",
                       description="Train PIISNE on the first train_samples (7500) samples of "
                       "each recording and write one checkpoint file.")
    _inputs(p)
    p.add_argument("--out", required=True, metavar="MODEL.pt", help="checkpoint to write")
    p.add_argument("--config", help="TOML file ([params], [piisne_train])")
    p.add_argument("--recipe", choices=["adam_lbfgs", "paper"], default="adam_lbfgs",
                   help="default Adam->L-BFGS recipe, or the paper's protocol verbatim")
    p.add_argument("--seed", type=int, help="random seed (default 0)")
    p.add_argument("--no-li", action="store_true", help="train without L_ID (ablation)")
    p.add_argument("--transfer", action="store_true",
                   help="for use on other subjects: add quasi-static virtual points over the "
                   "reachable band (10/10 seeds transferred vs 8/10; less accurate in-subject)")
    p.set_defaults(func=cmd_train, out_kind="file")

    p = sub.add_parser("train-amortized", parents=[shared["progress"]],
                       help="train the amortized PIISNE on simulations (the shipped weights)",
                       description="Simulate the domain-randomised training set and train the "
                       "windowed network; with the defaults this reproduces the checkpoint "
                       "shipped in neural/weights/amortized.pt. Uses a GPU when present "
                       "(--device auto), never needs one.")
    p.add_argument("--out", required=True, metavar="MODEL.pt", help="checkpoint to write")
    p.add_argument("--seed", type=int, default=0, help="training seed (default 0)")
    p.add_argument("--config", help="TOML file ([amortized_train]: AmortizedConfig fields)")
    p.add_argument("--device", default=None, help="auto (default), cpu or cuda[:k]")
    p.set_defaults(func=cmd_train_amortized)

    p = sub.add_parser("cross-eval",
                       parents=[shared["jobs"], shared["progress"], shared["figures"]],
                       help="train one PIISNE per recording, test on all",
                       description="Cross-subject study: one model per recording (source), "
                       "evaluated on every recording (target); matrices, heatmaps, violins, "
                       "best/worst off-diagonal cases.")
    _inputs(p)
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--config", help="TOML file ([params], [piisne_train])")
    p.add_argument("--ablate-li", action="store_true", help="train without L_ID (ablation)")
    p.add_argument("--transfer", action="store_true", help="train with virtual points "
                   "(see baroinv train --help)")
    p.set_defaults(func=cmd_cross_eval, out_kind="dir")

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
    return ap


def claim_output(args):
    """The command's output, checked and locked for the run (``baroinv.baroreflex.run.outputs``):
    never
    an input (recordings, config, weights, gains, cuff file), never an existing file where a
    folder is meant, refused while another run writes it."""
    from baroinv.baroreflex.run.outputs import claim_output_dir, claim_output_file

    kind = getattr(args, "out_kind", None)
    if kind is None:
        return contextlib.nullcontext()
    inputs = list(getattr(args, "inputs", None) or getattr(args, "sources", None) or [])
    inputs += [v for k in ("config", "weights", "gains", "bp_calibration")
               if (v := getattr(args, k, None))]
    return (claim_output_dir if kind == "dir" else claim_output_file)(args.out, inputs)


def main(argv=None) -> int:
    from baroinv.baroreflex.run.outputs import OutputError

    parser = build_parser()
    args = parser.parse_args(argv)
    interrupt_on_sigterm()
    from baroinv.baroreflex.run.plotting import set_default_format

    set_default_format(getattr(args, "format", None))
    try:
        with claim_output(args):
            return args.func(args)
    except (CLIError, RecordingError, ConfigError, OutputError, BatchError) as err:
        print(f"baroinv: error: {err}", file=sys.stderr)
        return EXIT_FAILED
    except KeyboardInterrupt:
        print("baroinv: interrupted; finished results are kept", file=sys.stderr)
        return EXIT_INTERRUPTED


def console() -> None:
    """Entry point of the ``baroinv`` script. An interrupted run exits at once: workers are
    gone and results are on disk, and unloading the libraries (torch alone, about 1 s) would
    hold Ctrl-C's answer back."""
    code = main()
    if code == EXIT_INTERRUPTED:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    sys.exit(code)


if __name__ == "__main__":
    console()
