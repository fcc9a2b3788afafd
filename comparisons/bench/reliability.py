"""Rerun of issue 14's reliability categories as a new user would meet them; prints a table.

Every case runs the real command line in a subprocess (``python -m baroinv ...``) with a
timeout, and is classified as

    clean       the expected outcome: a refusal is one ``baroinv: error:`` line (``check``:
                one line per unreadable file) and a non-zero exit; a run that should
                work exits 0 and passes its check
    traceback   "Traceback" on stderr (or, in-process, an exception other than the
                project's error type)
    hang        still running at the timeout
    partial     a refused run left a (non-hidden) file in its output

and the invariants are counted across all cases: input files changed (overwritten), stale
skips (a result reused for another method/config/input), orphan worker processes 5 s after
SIGTERM/SIGKILL of the main process.

    python -m baroinv.comparisons.bench.reliability [--keep DIR] [--generated 650]
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from collections import defaultdict
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
ENV = {**os.environ, "PYTHONPATH": str(ROOT)}
TIMEOUT_S = 60


class Tally:
    def __init__(self):
        self.rows = defaultdict(lambda: defaultdict(int))
        self.notes = []
        self.invariants = defaultdict(int)

    def add(self, category, outcome, note=""):
        self.rows[category]["tried"] += 1
        self.rows[category][outcome] += 1
        if outcome != "clean":
            self.notes.append(f"{category}: {outcome}: {note}")

    def table(self) -> str:
        cols = ("tried", "clean", "traceback", "hang", "partial", "wrong")
        lines = ["| category | " + " | ".join(cols) + " |", "|---" * (len(cols) + 1) + "|"]
        for cat, row in self.rows.items():
            lines.append(f"| {cat} | " + " | ".join(str(row.get(c, 0)) for c in cols) + " |")
        total = {c: sum(r.get(c, 0) for r in self.rows.values()) for c in cols}
        lines.append("| **all** | " + " | ".join(str(total[c]) for c in cols) + " |")
        return "\n".join(lines)


def baroinv(*argv, timeout=TIMEOUT_S, **kw):
    """(rc or None on timeout, stdout, stderr, seconds)."""
    start = time.monotonic()
    try:
        p = subprocess.run([sys.executable, "-m", "baroinv", *map(str, argv)],
                           capture_output=True, text=True, timeout=timeout, env=ENV, **kw)
    except subprocess.TimeoutExpired as err:
        return None, err.stdout or "", err.stderr or "", time.monotonic() - start
    return p.returncode, p.stdout, p.stderr, time.monotonic() - start


def visible_files(folder) -> set[str]:
    folder = Path(folder)
    if not folder.is_dir():
        return set()
    return {str(p.relative_to(folder)) for p in folder.rglob("*")
            if p.is_file() and not any(part.startswith(".") for part in
                                       p.relative_to(folder).parts)}


def digest(paths) -> dict:
    return {str(p): hashlib.sha256(Path(p).read_bytes()).hexdigest() for p in paths}


def refusal(tally, category, argv, out=None, expect="", timeout=TIMEOUT_S):
    """A run that must be refused: one error line, non-zero exit, nothing written."""
    before = visible_files(out) if out else set()
    rc, _, err, _ = baroinv(*argv, timeout=timeout)
    lines = err.strip().splitlines()
    if rc is None:
        outcome = "hang"
    elif "Traceback" in err:
        outcome = "traceback"
    elif out and visible_files(out) - before:
        outcome = "partial"
    elif rc == 0 or not lines or not _error_line(argv, lines[-1]) or (
            expect and expect not in err):
        outcome = "wrong"
    else:
        outcome = "clean"
    tally.add(category, outcome, f"{' '.join(map(str, argv))[:120]} -> rc {rc}: "
              f"{lines[-1][:160] if lines else ''}")


def _error_line(argv, line: str) -> bool:
    """The one line of a refusal; ``check`` lists each unreadable file on a line of its own
    (after a count) instead, since it carries on past them."""
    if argv[0] == "check" and line.strip().startswith(str(argv[1])):
        return True
    return line.startswith("baroinv: error:")


def write_rec(path, t, H, P=None, Psp=None):
    from baroinv.baroreflex.data.recording import Recording, write_recording_csv

    write_recording_csv(Recording(t, H, P, Psp, name=Path(path).stem), path)


def simulated(folder, n, duration, seed=0):
    from baroinv.baroreflex.data.recording import write_recording_csv
    from baroinv.baroreflex.data.synthetic import SyntheticConfig, generate

    folder.mkdir(parents=True, exist_ok=True)
    for rec in generate(n, seed, SyntheticConfig(duration_s=duration, fs_hz=5, noise_bpm=1)):
        write_recording_csv(rec, folder / f"{rec.name}.csv")
    return sorted(folder.glob("*.csv"))


def children_of(pid) -> list[int]:
    kids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            kids.append(int(stat.parent.name))
    return kids


def alive(pid) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state not in ("Z", "X")


# ------------------------------------------------------------------ categories


def inputs_never_written(t: Tally, w: Path, recs: list[Path]):
    cat = "1 inputs never written"
    folder = recs[0].parent
    before = digest(recs)
    link = w / "link_to_inputs"
    link.symlink_to(folder)
    refusal(t, cat, ["solve", folder, "--out", folder, "--no-progress"], folder)
    refusal(t, cat, ["solve", folder, "--out", folder, "--force", "--no-progress"], folder)
    refusal(t, cat, ["solve", recs[0], "--out", folder.parent, "--no-progress"])
    refusal(t, cat, ["solve", folder, "--out", link, "--no-progress"], folder)
    refusal(t, cat, ["compare", folder, "--methods", "algebraic", "--out", folder,
                     "--no-progress"], folder)
    refusal(t, cat, ["ingest", folder, "--out", folder, "--no-progress"], folder)
    other = w / "other"
    other.mkdir()
    (other / recs[0].name).write_bytes(recs[0].read_bytes())
    solo = w / "solo"
    solo.mkdir()
    write_rec(solo / recs[0].name, np.arange(300) * 0.2, np.full(300, 70.0))
    refusal(t, cat, ["solve", solo / recs[0].name, "--out", other, "--no-progress"])
    changed = [p for p, h in digest(recs).items() if before[p] != h]
    changed += [] if (other / recs[0].name).read_bytes() == recs[0].read_bytes() else ["other"]
    t.invariants["inputs overwritten"] += len(changed)


def stale_skips(t: Tally, w: Path, recs: list[Path]):
    cat = "2 reuse key + lock"
    folder, out = recs[0].parent, w / "reuse"
    n = len(recs)
    cfg = w / "other.toml"
    cfg.write_text("[algebraic.preprocess]\nsavgol_window_s = 16.0\n")
    steps = [  # (argv, expected "X done, Y skipped")
        (["--method", "ocp"], (n, 0)),
        (["--method", "algebraic"], (n, 0)),
        (["--method", "algebraic"], (0, n)),
        (["--method", "algebraic", "--config", cfg], (n, 0)),
        (["--method", "algebraic", "--config", cfg], (0, n)),
        (["--method", "smo"], (n, 0)),
        (["--method", "algebraic"], (n, 0)),
    ]
    for extra, (done, skipped) in steps:
        rc, so, err, _ = baroinv("solve", folder, "--out", out, "--jobs", "2", "--no-progress",
                                 *extra)
        ok = rc == 0 and f"{done} done, {skipped} skipped" in so
        stale = f"0 done, {n} skipped" in so and skipped == 0
        t.invariants["stale skips"] += int(stale)
        t.add(cat, "traceback" if "Traceback" in err else ("clean" if ok else "wrong"),
              f"{extra}: {so.strip().splitlines()[:1]}")
    # the input changes under the same name: redone
    backup = recs[0].read_bytes()
    write_rec(recs[0], np.arange(600) * 0.2, 75 + 3 * np.sin(np.arange(600) / 20))
    rc, so, err, _ = baroinv("solve", folder, "--out", out, "--no-progress")
    recs[0].write_bytes(backup)
    t.invariants["stale skips"] += int(f"0 done, {n} skipped" in so)
    t.add(cat, "clean" if f"1 done, {n - 1} skipped" in so else "wrong", so.strip()[:120])
    # two concurrent runs into one folder: one is refused, the other finishes
    conc = w / "concurrent"
    procs = [subprocess.Popen([sys.executable, "-m", "baroinv", "solve", folder, "--method",
                               "ocp", "--out", conc, "--jobs", "1", "--no-progress"],
                              stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              env=ENV) for _ in range(2)]
    outs = [p.communicate(timeout=300) for p in procs]
    rcs = sorted(p.returncode for p in procs)
    refused = sum("another baroinv run" in e for _, e in outs)
    ok = rcs == [0, 1] and refused == 1 and len(list(conc.glob("*.json"))) == n
    t.add(cat, "traceback" if any("Traceback" in e for _, e in outs) else
          ("clean" if ok else "wrong"), f"concurrent rcs {rcs}, refused {refused}")


def gaps(t: Tally, w: Path):
    cat = "4 gaps / ms"
    from baroinv.baroreflex.data.synthetic import SyntheticConfig, generate

    rec = next(iter(generate(1, 7, SyntheticConfig(duration_s=900, fs_hz=5, noise_bpm=1))))
    keep = (rec.t < 150) | (rec.t >= 750)
    src = w / "gaps"
    src.mkdir()
    write_rec(src / "holed.csv", rec.t[keep], rec.H[keep], rec.P[keep], rec.Psp[keep])
    for method in ("algebraic", "ocp", "smo"):
        out = w / f"gaps_{method}"
        rc, so, err, _ = baroinv("solve", src / "holed.csv", "--method", method, "--out", out,
                                 "--no-progress")
        try:
            arr = np.loadtxt(out / "holed.csv", delimiter=",", skiprows=1)
            diag = json.loads((out / "holed.json").read_text())
            inside = int(np.sum((arr[:, 0] > 150) & (arr[:, 0] < 750)))
            flagged = int(np.sum(arr[:, 7].astype(int) & 8 > 0))
            ok = rc == 0 and inside == 0 and flagged == 2 and len(diag["gaps"]) == 1
        except (OSError, ValueError, KeyError) as e:
            ok, inside, flagged = False, -1, -1
            err += repr(e)
        t.invariants["invented samples in a gap"] += max(inside, 0)
        t.add(cat, "traceback" if "Traceback" in err else ("clean" if ok else "wrong"),
              f"{method}: rc {rc} inside {inside} flagged {flagged} {err[-200:]}")
    ms = w / "ms.csv"
    ms.write_text("t,H\n" + "\n".join(f"{200 * i},{h:.2f}" for i, h in enumerate(rec.H[:3000])))
    refusal(t, cat, ["solve", ms, "--out", w / "ms_out", "--no-progress"], w / "ms_out",
            expect="milliseconds")
    refusal(t, cat, ["check", ms], expect="milliseconds")


def signals(t: Tally, w: Path, long_recs: list[Path]):
    cat = "5 signals"
    folder = long_recs[0].parent

    def start(out, *extra):
        p = subprocess.Popen([sys.executable, "-m", "baroinv", "solve", *extra, "--method",
                              "ocp", "--out", str(out), "--no-progress"],
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                             env=ENV, start_new_session=True)
        deadline = time.monotonic() + 60
        kids = []
        while time.monotonic() < deadline:
            kids = [k for k in children_of(p.pid) if alive(k)]
            if kids:
                break
            time.sleep(0.1)
        time.sleep(2.0)  # let them get into the solver
        return p, children_of(p.pid)

    for sig in (signal.SIGTERM, signal.SIGKILL):
        out = w / f"sig_{sig.name}"
        p, kids = start(out, folder, "--jobs", "2")
        os.kill(p.pid, sig)
        p.communicate(timeout=30)
        time.sleep(5.0)
        orphans = [k for k in kids if alive(k)]
        t.invariants[f"orphans 5 s after {sig.name}"] += len(orphans)
        for k in orphans:  # measured; now clean up what this script started
            os.kill(k, signal.SIGKILL)
        t.add(cat, "clean" if kids and not orphans else "wrong",
              f"{sig.name}: workers {kids}, orphans {orphans}")
    # a stale .part left by the SIGKILL run (or planted) is cleaned at the next run
    killed = w / "sig_SIGKILL"
    killed.mkdir(exist_ok=True)
    (killed / ".planted.csv.abcd.part").write_text("half")
    parts_before = len(list(killed.rglob(".*.part")))
    rc, so, err, _ = baroinv("solve", long_recs[0], "--method", "algebraic", "--out", killed,
                             "--no-progress")
    parts_after = len(list(killed.rglob(".*.part")))
    t.invariants["stale .part files after the next run"] += parts_after
    t.add(cat, "clean" if rc == 0 and parts_after == 0 else "wrong",
          f".part before {parts_before}, after {parts_after}")
    for label, extra in (("batch", [folder, "--jobs", "2"]), ("one file", [long_recs[0]])):
        out = w / f"int_{label.replace(' ', '_')}"
        p, kids = start(out, *extra)
        t0 = time.monotonic()
        os.killpg(p.pid, signal.SIGINT)
        try:
            _, err = p.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            t.add(cat, "hang", f"Ctrl-C {label}")
            continue
        took = time.monotonic() - t0
        time.sleep(1.0)
        orphans = [k for k in kids if alive(k)]
        ok = took < 1.0 and "interrupted" in err and "IPOPT" not in err and not orphans
        t.invariants["Ctrl-C seconds to exit (max)"] = max(
            t.invariants["Ctrl-C seconds to exit (max)"], round(took, 2))
        t.add(cat, "traceback" if "Traceback" in err else ("clean" if ok else "wrong"),
              f"Ctrl-C {label}: {took:.2f} s, rc {p.returncode}, {err.strip()[-120:]}")


def hampel_memory(t: Tally, w: Path):
    cat = "7 filter memory"
    import resource

    n = 300_000  # 300 s at 1 kHz
    tt = np.arange(n) * 1e-3
    H = 75 + 5 * np.sin(2 * np.pi * tt / 30)
    path = w / "khz.csv"
    path.write_text("t,H\n" + "\n".join(f"{a:.3f},{b:.3f}" for a, b in zip(tt, H,
                                                                            strict=True)))
    for argv in (["check", path], ["solve", path, "--out", w / "khz_out", "--no-progress"]):
        rc, so, err, secs = baroinv(*argv, timeout=300)
        rss_gb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1e6
        ok = rc == 0
        t.invariants[f"{argv[0]} 300 s @ 1 kHz: seconds"] = round(secs, 1)
        t.invariants["max child RSS GB (so far)"] = round(rss_gb, 2)
        t.add(cat, "hang" if rc is None else "traceback" if "Traceback" in err else
              ("clean" if ok else "wrong"), f"{argv[0]}: rc {rc} {err.strip()[-160:]}")


def tracebacks(t: Tally, w: Path, recs: list[Path]):
    cat = "8 one line, no traceback"
    rec = recs[0]
    big = w / "bigfield.csv"
    big.write_text("t,H\n0,\"" + "8" * 200_000 + "\"\n" + rec.read_text().split("\n", 2)[2])
    huge_t = w / "hugetime.csv"
    huge_t.write_text("t,H\n" + "\n".join(f"{1e300 * (1 + i / 10):g},70" for i in range(30)))
    zero = w / "zero.csv"
    zero.symlink_to("/dev/zero")
    fifo = w / "fifo.csv"
    os.mkfifo(fifo)
    for bad in (big, huge_t, zero, fifo):
        refusal(t, cat, ["solve", bad, "--out", w / f"o_{bad.stem}", "--no-progress"],
                w / f"o_{bad.stem}", timeout=20)
        refusal(t, cat, ["check", bad], timeout=20)
    binary = w / "binary.toml"
    binary.write_bytes(bytes(range(256)) * 8)
    for cfg in (w, binary, fifo):
        refusal(t, cat, ["check", rec, "--config", cfg], timeout=20)
    configs = {"ocp5": "ocp = 5\n", "sg_str": "[algebraic.preprocess]\nsavgol_window_s = "
               "\"12\"\n", "sg_neg": "[algebraic.preprocess]\nsavgol_order = -3\n",
               "fs_neg": "[algebraic.preprocess]\nfs_hz = -5.0\n",
               "fs_str": "[algebraic.preprocess]\nfs_hz = \"5\"\n",
               "maxiter": "[ocp]\nmax_iter = \"200\"\n"}
    for name, text in configs.items():
        (w / f"{name}.toml").write_text(text)
        refusal(t, cat, ["solve", rec, "--method", "ocp" if name in ("ocp5", "maxiter")
                         else "algebraic", "--config", w / f"{name}.toml", "--out",
                         w / f"o_{name}", "--no-progress"], w / f"o_{name}")
    for name, text, argv in (
            ("neps", "[stability]\nn_eps_sat = 0\n", ["stability", "--out", w / "o_neps"]),
            ("tneg", "[stability.bounds]\nT = -8.0\n", ["stability", "--out", w / "o_tneg"]),
            ("bs0", "[piisne_train]\nbatch_size = 0\n", ["train", rec, "--out", w / "m.pt"]),
            ("lrneg", "[piisne_train]\nadam_lr = -0.1\n", ["train", rec, "--out", w / "m.pt"])):
        (w / f"{name}.toml").write_text(text)
        refusal(t, cat, [*argv, "--config", w / f"{name}.toml"],
                argv[argv.index("--out") + 1] if argv[0] == "stability" else None)
    nocfg, nan = checkpoints(w)
    refusal(t, cat, ["solve", rec, "--method", "piisne", "--weights", nocfg, "--out",
                     w / "o_nocfg", "--no-progress"], w / "o_nocfg")
    refusal(t, cat, ["compare", rec, "--methods", "algebraic,piisne", "--weights", nocfg,
                     "--out", w / "o_cmp", "--no-progress"], w / "o_cmp")
    garbage = w / "garbage.pt"
    garbage.write_bytes(os.urandom(2000))
    refusal(t, cat, ["compare", rec, "--methods", "piisne", "--weights", garbage,
                     "--out", w / "o_cmp2", "--no-progress"], w / "o_cmp2")
    blocker = w / "existing_file.txt"
    blocker.write_text("keep\n")
    commands = [["simulate", "--n", "1", "--duration", "30", "--no-progress"],
                ["ingest", rec, "--no-progress"], ["check", rec],
                ["solve", rec, "--no-progress"], ["validate-bp", rec, "--method", "algebraic"],
                ["smo-calibrate", rec], ["compare", rec, "--methods", "algebraic",
                                         "--no-progress"],
                ["train", rec, "--no-progress"], ["cross-eval", rec, rec, "--no-progress"],
                ["stability"]]
    for argv in commands:
        if argv[0] == "check":
            continue  # writes nothing
        for out in (blocker, blocker / "sub", "/proc/baroinv_out"):
            target = out if argv[0] not in ("smo-calibrate", "train") else (
                w if out == blocker else out)
            refusal(t, cat, [*argv, "--out", target], timeout=30)
    t.invariants["existing file overwritten by --out"] += int(blocker.read_text() != "keep\n")
    return nan


def checkpoints(w: Path):
    import torch
    from baroinv.baroreflex.model.parameters import Parameters
    from baroinv.neural.checkpoint import save_checkpoint
    from baroinv.neural.inputs import Normalisation
    from baroinv.neural.network import PIISNENet
    from baroinv.neural.train import PIISNEConfig

    torch.manual_seed(0)
    net = PIISNENet()
    norm = Normalisation(75.0, 5.0, 0.0, 100.0)
    nocfg = w / "nocfg.pt"
    save_checkpoint(nocfg, net, norm, Parameters(), PIISNEConfig().to_dict(), {})
    blob = torch.load(nocfg, weights_only=True)
    del blob["config"]
    torch.save(blob, nocfg)
    with torch.no_grad():
        for p in net.parameters():
            p.fill_(float("nan"))
    nan = w / "nan.pt"
    save_checkpoint(nan, net, norm, Parameters(), PIISNEConfig().to_dict(), {})
    return nocfg, nan


def config_schema(t: Tally, w: Path, rec: Path):
    cat = "9 config schema"
    cases = {"typo": ("[algebriac.margins]\neps_sat = 0.02\n", "unknown section"),
             "toplevel": ("H0_bpm = 90.0\n", "not a section"),
             "bool": ("[params]\nH0_bpm = true\n", "H0_bpm"),
             "inf": ("[params]\nH0_bpm = inf\n", "H0_bpm"),
             "nan": ("[algebraic.margins]\neps_sat = nan\n", "eps_sat"),
             "negwin": ("[algebraic.preprocess]\nhampel_window_s = -4.0\n", "hampel_window_s"),
             "astab": ("[algebraic.margins]\neps_deg = 10.0\n", "A_stab empty"),
             "ocpastab": ("[ocp.problem.margins]\neps_deg = 10.0\n", "A_stab empty")}
    for name, (text, expect) in cases.items():
        path = w / f"schema_{name}.toml"
        path.write_text(text)
        method = "ocp" if name.startswith("ocp") else "algebraic"
        refusal(t, cat, ["solve", rec, "--method", method, "--config", path, "--out",
                         w / f"o_s_{name}", "--no-progress"], w / f"o_s_{name}", expect=expect)


def nan_checkpoint(t: Tally, w: Path, rec: Path, nan: Path):
    cat = "10 NaN checkpoint"
    for argv in (["solve", rec, "--method", "piisne", "--weights", nan, "--out", w / "o_nan",
                  "--no-progress"],
                 ["compare", rec, "--methods", "piisne", "--weights", nan, "--out",
                  w / "o_nan_cmp", "--no-progress"]):
        refusal(t, cat, argv, argv[argv.index("--out") + 1], expect="not finite")


def csv_details(t: Tally, w: Path):
    cat = "11 rows, modes, fields"
    rows = [f"{0.2 * i:.1f},80" for i in range(400)]
    rows[302] = "60.4,abc"
    blank = w / "blank.csv"
    blank.write_text("t,H\n\n\n" + "\n".join(rows[:100]) + "\n\n" + "\n".join(rows[100:]))
    refusal(t, cat, ["check", blank], expect="row 307:")
    good = "\n".join(f"{0.2 * i:.1f},{80 + i % 3}" for i in range(50))
    extra = w / "extra.csv"
    extra.write_text("t,H\n" + good.replace("0.4,82", "0.4,82,9"))
    refusal(t, cat, ["check", extra], expect="fields")
    dup = w / "dup.csv"
    dup.write_text("t,H,H\n" + good.replace("\n", ",90\n") + ",90")
    refusal(t, cat, ["check", dup], expect="more than once")
    ok = w / "ok.csv"
    ok.write_text("t,H\n" + good)
    out = w / "modes"
    rc, _, err, _ = baroinv("solve", ok, "--out", out, "--no-progress",
                            preexec_fn=lambda: os.umask(0o022))
    modes = {oct(p.stat().st_mode & 0o777) for p in out.glob("ok.*")}
    t.add(cat, "clean" if rc == 0 and modes == {"0o644"} else "wrong", f"modes {modes}")


def generated_csvs(t: Tally, w: Path, n: int):
    """Many malformed CSVs through the reader in-process (a subprocess each would take
    minutes): the outcome is a Recording or a one-line RecordingError, nothing else."""
    cat = "generated bad CSVs (in-process)"
    from baroinv.baroreflex.data.recording import RecordingError, read_recording_csv

    rng = random.Random(14)
    good = ["t,H,P"] + [f"{0.2 * i:.1f},{75 + 5 * np.sin(i / 9):.2f},{90 + i % 7}"
                        for i in range(60)]
    junk = ["", " ", "nan", "inf", "-1", "abc", "1e309", "\"", "0x1", "1,2", "\x00", "8" * 9,
            "300000", "-0", "1e-400", "١"]
    path = w / "gen.csv"
    for _ in range(n):
        lines = list(good)
        for _ in range(rng.randint(1, 4)):
            k = rng.randrange(len(lines))
            op = rng.randrange(8)
            cells = lines[k].split(",")
            if op == 0:
                cells[rng.randrange(len(cells))] = rng.choice(junk)
            elif op == 1:
                cells.append(rng.choice(junk))
            elif op == 2:
                cells.pop(rng.randrange(len(cells)))
            elif op == 3:
                lines.insert(k, "")
            elif op == 4:
                lines[k], lines[-1] = lines[-1], lines[k]
            elif op == 5:
                lines = lines[:k + 1]
            elif op == 6:
                cells = [c.upper() for c in cells]
            else:
                lines.insert(k, lines[k])
            lines[k] = ",".join(cells) if op not in (3, 4, 5, 7) else lines[k]
        data = "\n".join(lines).encode()
        if rng.random() < 0.1:
            data = bytes(b ^ (rng.random() < 0.02) * rng.randrange(256) for b in data)
        path.write_bytes(data)
        try:
            read_recording_csv(path)
            t.add(cat, "clean")
        except RecordingError as err:
            t.add(cat, "clean" if "\n" not in str(err) else "wrong", str(err)[:100])
        except Exception as err:  # noqa: BLE001 - this is what is being counted
            t.add(cat, "traceback", f"{type(err).__name__}: {err}"[:160])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--keep", help="work in this folder (default: a temporary one)")
    ap.add_argument("--generated", type=int, default=650, help="generated bad CSVs")
    args = ap.parse_args(argv)
    w = Path(args.keep or tempfile.mkdtemp(prefix="baroinv-reliability-"))
    w.mkdir(parents=True, exist_ok=True)
    t = Tally()
    start = time.monotonic()
    recs = simulated(w / "inputs", 4, 120, seed=1)
    long_recs = simulated(w / "long", 3, 3000, seed=2)
    inputs_never_written(t, w, recs)
    stale_skips(t, w, recs)
    gaps(t, w)
    signals(t, w, long_recs)
    hampel_memory(t, w)
    nan = tracebacks(t, w, recs)
    config_schema(t, w, recs[0])
    nan_checkpoint(t, w, recs[0], nan)
    csv_details(t, w)
    generated_csvs(t, w, args.generated)
    print(t.table())
    print()
    for k, v in t.invariants.items():
        print(f"{k}: {v}")
    print(f"\n{len(t.notes)} case(s) not clean")
    for note in t.notes:
        print(f"  {note}")
    print(f"({time.monotonic() - start:.0f} s; work folder {w})")


if __name__ == "__main__":
    main()
