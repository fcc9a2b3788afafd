"""Commands that make or inspect recordings: ``simulate``, ``check``, ``ingest``."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from baroinv.baroreflex.data.recording import RecordingError, read_recording_csv
from baroinv.baroreflex.run.batch import run_batch
from baroinv.cli.common import (
    EXIT_FAILED,
    EXIT_OK,
    MAX_GRID_HZ,
    MAX_SIMULATED_S,
    CLIError,
    add_inputs,
    bounded,
    collect_inputs,
    count,
    load_config,
    method_config,
    params_from,
)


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
        for problem in rec.assumption_problems():  # estimated all the same, but say so
            print(f"  warning: {problem}")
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




def _scenario_names() -> dict[str, str]:
    from baroinv.baroreflex.data.synthetic import SCENARIOS

    return {name: f"{name}: {cls.summary}".replace("%", "%%") for name, cls in SCENARIOS.items()}


def add_simulate(sub, shared) -> None:
    """``baroinv simulate``"""
    p = sub.add_parser("simulate", parents=[shared["progress"]],
                       help="write the synthetic dataset (paper VIII.C)",
                       description="Simulate recordings driven by random P_sp envelopes and "
                       "write one CSV (t,H,P,Psp) per recording plus manifest.json.")
    p.add_argument("--n", type=count, default=500, help="number of recordings (paper: 500)")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument("--scenario", choices=list(_scenario_names()),
                   help="a scenario class (baroinv.baroreflex.data.synthetic) instead of the "
                   "paper's "
                   "generator: " + "; ".join(_scenario_names().values()))
    p.add_argument("--duration", type=bounded(MAX_SIMULATED_S, "s"),
                   help="seconds (default 1000; scenarios 600; at most 24 h)")
    p.add_argument("--fs", type=float, help="output rate in Hz (default 10; scenarios 5)")
    p.add_argument("--noise-bpm", type=float,
                   help="white noise on H, bpm (default 0; scenarios: their own)")
    p.add_argument("--beats", action="store_true",
                   help="form H from beat times (sample-and-hold of 60/RR)")
    p.add_argument("--ectopic-rate", type=float, default=0.0,
                   help="fraction of beats with a 15-30 bpm ectopic spike")
    p.add_argument("--config", help="TOML file with a [params] table")
    p.set_defaults(func=cmd_simulate, out_kind="dir")


def add_check(sub, shared) -> None:
    """``baroinv check``"""
    p = sub.add_parser("check", help="print the left-invertibility report of recordings",
                       description="For each recording: fractions of samples violating C_LI "
                       "and A_stab, the longest violating run, and the reachable H band.")
    add_inputs(p)
    p.add_argument("--config", help="TOML file ([params], [algebraic.preprocess], "
                   "[algebraic.margins])")
    p.set_defaults(func=cmd_check)


def add_ingest(sub, shared) -> None:
    """``baroinv ingest``"""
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
    p.add_argument("--fs", type=bounded(MAX_GRID_HZ, "Hz"), default=5.0,
                   help=f"output rate in Hz (default 5, at most {MAX_GRID_HZ:g})")
    p.add_argument("--columns", metavar="MAP", help="column mapping for beat/RR/HR tables, "
                   "e.g. t=time,rr=RR_ms (keys: beat, rr, rr_ms, rr_s, t, h)")
    p.add_argument("--empatica-source", choices=["hr", "ibi"], default="hr",
                   help="Empatica folders: H from HR.csv (default) or from IBI.csv's beats")
    p.set_defaults(func=cmd_ingest, out_kind="dir")
