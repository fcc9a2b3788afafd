"""Run the benchmark scripts in their documented configurations and write docs/benchmarks.md.

    python -m baroinv.comparisons.bench.report [--quick] [--out docs/benchmarks.md]
        [--sections scenarios,ocp,...] [--list]          (also: make bench)

Each section is one script run as a subprocess (``python -m MODULE ARGS``); its printed
output is captured and copied into the file verbatim, with the command, the seeds it draws
and its wall time [s]. A section that fails (non-zero exit or its time limit) is reported
with its command and the last lines of its stderr, and the others still run. The file starts
with the date (UTC), the machine (cores, load average) and the git commit, and is written
atomically (a temporary file, then a rename), so a killed run leaves the previous file.

``--quick`` runs the scripts on a few small recordings (about 8 min in all on a loaded
2-core machine; the reliability rerun, which has no small configuration, is left out): it
checks that the scripts and this report work, and its numbers mean nothing. The full run
is sized for about 40 min on a 2-core machine.
"""

from __future__ import annotations

import argparse
import datetime as dt
import os
import platform
import shlex
import signal
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from baroinv.baroreflex.data.atomic import write_text_atomic

ROOT = Path(__file__).resolve().parents[2]
TAIL_LINES = 30


@dataclass(frozen=True)
class Section:
    """One script run. ``args`` / ``quick`` are its arguments in the full / quick report
    (``quick`` None: left out of the quick report, the script having no small
    configuration); ``"{tmp}"`` in them is replaced by a fresh temporary folder. ``limit_s`` /
    ``quick_limit_s``: the full / quick run's time limit [s], after which the script and
    every process it started are killed."""

    key: str
    title: str
    module: str
    args: tuple[str, ...]
    quick: tuple[str, ...] | None
    seeds: str
    about: str
    limit_s: float = 900.0
    quick_limit_s: float = 300.0
    quick_seeds: str = ""  # the quick run's seeds where they differ from ``seeds``


SECTIONS: tuple[Section, ...] = (
    Section(
        "scenarios", "Scenario suite: every study method, default against its oracle",
        "baroinv.comparisons.bench.scenarios",
        ("--n", "2", "--seed", "500", "--jobs", "2"),
        ("--n", "1", "--seed", "500", "--scenarios", "slow,fast",
         "--methods", "static,algebraic,ocp", "--jobs", "2"),
        "500 (2 recordings per class; the oracle grids, the ukf's above all, take most of it)",
        "P_sp SMAPE / NRMSE per scenario class (600 s at 5 Hz), mean and std over the "
        "recordings; the oracle is each method's best grid point scored against the truth.",
        limit_s=1200.0, quick_seeds="500 (1 recording per class)"),
    Section(
        "scenarios-2", "Scenario suite, a second seed, defaults only",
        "baroinv.comparisons.bench.scenarios",
        ("--n", "4", "--seed", "510", "--no-oracle", "--jobs", "2"),
        ("--n", "1", "--seed", "510", "--scenarios", "beats", "--methods", "static,ocp",
         "--no-oracle", "--jobs", "2"),
        "510 (4 recordings per class)",
        "The defaults on fresh recordings (no oracle grids).",
        limit_s=1200.0, quick_seeds="510 (1 recording)"),
    Section(
        "regularizer", "The OCP's regulariser: tv2+tv against tv2",
        "baroinv.comparisons.bench.regularizer",
        ("--seeds", "1400-1401", "--n", "4", "--jobs", "2", "--no-progress"),
        ("--seeds", "1400", "--n", "1", "--scenarios", "slow", "--jobs", "2", "--no-progress"),
        "1400-1401 (4 recordings per class and seed)",
        "Pooled, per seed and paired per recording, with static and algebraic beside.",
        quick_seeds="1400 (1 recording)"),
    Section(
        "ocp", "Inverse OCP: compute in N and the 3k -> 30k growth",
        "baroinv.comparisons.bench.ocp",
        ("--sections", "scaling,growth,infeasible", "--sizes", "3000,7501,30000"),
        ("--sections", "scaling,infeasible", "--sizes", "3000"),
        "fixed inside the script",
        "Build + solve time and peak memory per size; growth in paired rounds."),
    Section(
        "algebraic", "Algebraic inverse: accuracy and compute",
        "baroinv.comparisons.bench.algebraic", (), ("--n", "2"),
        "fixed inside the script (100-102, 11, 1, 3)",
        "Noise-free errors, 12 recordings at 1 bpm, time per recording."),
    Section(
        "bands", "Credible bands of the OCP (Laplace)",
        "baroinv.comparisons.bench.bands",
        ("--n", "4", "--seeds", "800,801", "--cost"),
        ("--n", "1", "--seeds", "800", "--scenarios", "slow", "--duration", "300"),
        "800, 801 (4 recordings per class and seed)",
        "Coverage of the 90 % bands, width, RMSE, width / RMSE and the band's cost.",
        quick_seeds="800 (1 recording)"),
    Section(
        "conformal-amortized", "Conformal bands: amortized PIISNE",
        "baroinv.comparisons.bench.conformal_bands",
        ("--method", "piisne_amortized", "--seeds", "910,911"),
        ("--method", "piisne_amortized", "--seeds", "910", "--n", "1"),
        "910, 911 (held out; 3 recordings per class and seed)",
        "Coverage and width of the split-conformal 90 % band.",
        quick_seeds="910 (1 recording per class)"),
    Section(
        "conformal-algebraic", "Conformal bands: algebraic inverse",
        "baroinv.comparisons.bench.conformal_bands",
        ("--method", "algebraic", "--seeds", "910,911"),
        ("--method", "algebraic", "--seeds", "910", "--n", "1"),
        "910, 911 (held out; 3 recordings per class and seed)",
        "Coverage and width of the split-conformal 90 % band.",
        quick_seeds="910 (1 recording per class)"),
    Section(
        "amortized", "Amortized PIISNE (shipped weights) against the other methods",
        "baroinv.comparisons.bench.amortized",
        ("--seeds", "101,102,103", "--n", "2", "--faithful-n", "1", "--folder", "200"),
        ("--seeds", "101", "--n", "1", "--faithful-n", "0", "--folder", "0",
         "--methods", "amortized,algebraic,static"),
        "101-103 (2 recordings per class and seed)",
        "P_sp and P SMAPE / NRMSE per class, inference time, a folder through `solve`.",
        quick_seeds="101 (1 recording per class)"),
    Section(
        "piisne", "PIISNE (faithful, per recording): held-out accuracy and compute",
        "baroinv.comparisons.bench.piisne",
        ("--sections", "timing,within"),
        ("--sections", "timing"),
        "fixed inside the script",
        "Within-subject held-out accuracy (default recipe and the paper's protocol verbatim), "
        "training and inference time. (Its cross-subject and L_ID ablation sections train "
        "dozens of models: run them alone.)"),
    Section(
        "reliability", "Reliability: the command line as a new user meets it",
        "baroinv.comparisons.bench.reliability",
        ("--generated", "200"), None,
        "1, 2 (simulated inputs) and the generated bad CSVs",
        "Each case's outcome (clean, traceback, hang, partial) and the invariants. "
        "(Its fixed cases take minutes: the quick report leaves it out.)"),
    Section(
        "stability", "Stability constant C_H", "baroinv",
        ("stability", "--out", "{tmp}"),
        ("stability", "--out", "{tmp}"),
        "none (a deterministic sweep)",
        "log10 C_H over the margins, A_stab's empty cells, simulated pairs."),
)


@dataclass
class Outcome:
    section: Section
    command: str
    rc: int | None  # None: killed at its time limit
    seconds: float
    stdout: str
    stderr: str
    quick: bool = False


def run_section(sec: Section, quick: bool) -> Outcome:
    """Run one section's script in a subprocess and capture what it prints."""
    limit = sec.quick_limit_s if quick else sec.limit_s
    with tempfile.TemporaryDirectory(prefix=f"baroinv-bench-{sec.key}-") as tmp:
        args = [a.replace("{tmp}", tmp) for a in (sec.quick if quick else sec.args)]
        argv = [sys.executable, "-m", sec.module, *args]
        shown = " ".join(["python", "-m", sec.module,
                          *(shlex.quote(a.replace(tmp, "DIR")) for a in args)])
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        t0 = time.perf_counter()
        # its own session, so that a time limit or Ctrl-C ends the scripts' own subprocesses
        proc = subprocess.Popen(argv, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                text=True, cwd=ROOT, env=env, start_new_session=True)
        try:
            out, err = proc.communicate(timeout=limit)
            rc = proc.returncode
        except subprocess.TimeoutExpired:
            _kill_group(proc)
            out, err = proc.communicate()
            rc, err = None, err + f"\n(killed at its time limit, {limit:.0f} s)"
        except BaseException:
            _kill_group(proc)
            proc.communicate()
            raise
        out, err = out.replace(tmp, "DIR"), err.replace(tmp, "DIR")
    return Outcome(sec, shown, rc, time.perf_counter() - t0, out, err, quick)


def _kill_group(proc: subprocess.Popen) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass


def _git(*args: str) -> str:
    try:
        return subprocess.run(["git", *args], check=False, capture_output=True, text=True,
                              cwd=ROOT, timeout=30).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return ""


def header(quick: bool, started: dt.datetime) -> list[str]:
    commit = _git("rev-parse", "HEAD") or "unknown"
    dirty = " (with uncommitted changes)" if _git("status", "--porcelain",
                                                  "--untracked-files=no") else ""
    load = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    lines = [
        "# Benchmarks",
        "",
        "Written by `make bench` (`python -m baroinv.comparisons.bench.report"
        + (" --quick" if quick else "") + "`); do not edit by hand. Each section is one "
        "benchmark script's output, copied as it printed it.",
        "",
        f"- date: {started:%Y-%m-%d %H:%M} UTC",
        (f"- machine: {platform.node()}, {os.cpu_count()} cores, {platform.machine()}, "
         f"{platform.system()} {platform.release()}; load average at start {load}"),
        f"- python {platform.python_version()}",
        f"- git commit: `{commit}`{dirty}",
    ]
    if quick:
        lines += ["", ("**Quick run**: a few small recordings per script, to check that the "
                       "scripts work. These numbers are not benchmarks.")]
    lines += ["", ("How each default was chosen, with the measurements behind it: "
                   "[measurements.md](measurements.md)."), ""]
    return lines


def section_text(o: Outcome) -> list[str]:
    sec = o.section
    status = ("ok" if o.rc == 0 else "FAILED: time limit" if o.rc is None
              else f"FAILED: exit {o.rc}")
    seeds = (o.quick and sec.quick_seeds) or sec.seeds
    lines = [f"## {sec.title}", "", sec.about, "",
             f"- command: `{o.command}`", f"- seeds: {seeds}",
             f"- wall time: {o.seconds:.0f} s", f"- status: {status}", ""]
    if o.rc == 0:
        lines += ["```", o.stdout.rstrip("\n") or "(printed nothing)", "```", ""]
    else:
        tail = o.stderr.rstrip("\n").splitlines()[-TAIL_LINES:]
        lines += [f"Last {len(tail)} lines of stderr:", "", "```", *tail, "```", ""]
        if o.stdout.strip():
            lines += ["Printed before it stopped:", "", "```", o.stdout.rstrip("\n"), "```", ""]
    return lines


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help="small runs that check the scripts work (minutes, not benchmarks)")
    ap.add_argument("--out", default=str(ROOT / "docs" / "benchmarks.md"))
    ap.add_argument("--sections", help="comma-separated keys (default: all; see --list)")
    ap.add_argument("--list", action="store_true", help="print the sections and exit")
    args = ap.parse_args(argv)
    if args.list:
        for s in SECTIONS:
            print(f"{s.key:20} python -m {s.module} {' '.join(s.args)}")
        return 0
    chosen = tuple(s for s in SECTIONS if s.quick is not None or not args.quick)
    if args.sections:
        keys = args.sections.split(",")
        unknown = sorted(set(keys) - {s.key for s in SECTIONS})
        if unknown:
            ap.error(f"unknown section(s): {', '.join(unknown)} (see --list)")
        chosen = tuple(s for s in chosen if s.key in keys)
    started = dt.datetime.now(dt.UTC)
    lines = header(args.quick, started)
    t0, failed = time.perf_counter(), []
    for k, sec in enumerate(chosen, 1):
        print(f"[{k}/{len(chosen)}] {sec.key} ...", file=sys.stderr, flush=True)
        o = run_section(sec, args.quick)
        print(f"[{k}/{len(chosen)}] {sec.key}: {'ok' if o.rc == 0 else 'FAILED'} "
              f"({o.seconds:.0f} s)", file=sys.stderr, flush=True)
        if o.rc != 0:
            failed.append(sec.key)
        lines += section_text(o)
    lines += [f"Total wall time: {time.perf_counter() - t0:.0f} s"
              + (f"; failed: {', '.join(failed)}" if failed else "") + "."]
    write_text_atomic(args.out, "\n".join(lines) + "\n")
    print(f"wrote {args.out}" + (f" ({len(failed)} section(s) failed)" if failed else ""),
          file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
