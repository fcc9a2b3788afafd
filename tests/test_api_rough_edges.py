"""Rough edges of the Python API found in a notebook (issue 31, items 8 and 10): each test
here failed before they were smoothed."""

import json
import os
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from baroinv.baroreflex.data import atomic
from baroinv.baroreflex.data import recording as recording_module
from baroinv.baroreflex.run.batch import BatchError, TaskResult, run_batch

import baroinv

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def sim():
    """One simulated recording (truth P and Psp), 120 s at 10 Hz, 1 bpm noise."""
    return baroinv.simulate(1, seed=3, duration_s=120, noise_bpm=1.0)[0]


@pytest.fixture(scope="module")
def real(sim):
    """The same heart rate without truth, as a real recording is."""
    return baroinv.Recording(sim.t, sim.H, name="real")


# 1. compare() from a plain script runs in this process: no worker re-runs the script.

PLAIN_SCRIPT = """\
import sys

import torch  # noqa: F401  (a script that uses PyTorch: workers would then start by spawn)

import baroinv

print("script body ran", flush=True)
recs = baroinv.simulate(2, seed=4, duration_s=120, noise_bpm=0.5)
res = baroinv.compare(recs, sys.argv[1], methods=("static",), progress=False)
print("rows", len(res["rows"]), "failed", sum(r["failed"] for r in res["rows"]), flush=True)
"""


@pytest.mark.slow
def test_compare_from_a_plain_script_needs_no_main_guard(tmp_path):
    script = tmp_path / "plain.py"
    script.write_text(PLAIN_SCRIPT)
    out = subprocess.run([sys.executable, str(script), str(tmp_path / "out")], cwd=tmp_path,
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-3000:]
    assert "bootstrapping phase" not in out.stderr
    assert out.stdout.count("script body ran") == 1  # a spawned worker would print it again
    assert "rows 2 failed 0" in out.stdout
    assert (tmp_path / "out" / "metrics.json").is_file()


def _pid_task(name):
    return TaskResult(name, "done", info={"pid": os.getpid()})


def test_run_batch_jobs_0_runs_in_this_process_past_failures():
    def task(name):
        if name == "bad":
            raise RuntimeError("broken input\nsecond line")
        return _pid_task(name)  # a closure: jobs=0 pickles nothing

    summary = run_batch(task, [("a", ("a",)), ("bad", ("bad",)), ("c", ("c",))], jobs=0,
                        progress=False)
    assert [r.name for r in summary.results] == ["a", "bad", "c"]
    assert [r.status for r in summary.results] == ["done", "failed", "done"]
    assert summary.results[1].message == "RuntimeError: broken input"
    assert {r.info["pid"] for r in summary.results if not r.failed} == {os.getpid()}


def test_run_batch_jobs_0_lets_keyboard_interrupt_through():
    ran = []

    def task(name):
        ran.append(name)
        if name == "b":
            raise KeyboardInterrupt
        return TaskResult(name, "done")

    with pytest.raises(KeyboardInterrupt):
        run_batch(task, [(n, (n,)) for n in "abc"], jobs=0, progress=False)
    assert ran == ["a", "b"]  # stopped at once, "c" never started


@pytest.mark.parametrize("jobs", [-1, 1.5, "2", True])
def test_run_batch_refuses_a_jobs_that_is_no_count(jobs):
    with pytest.raises(BatchError, match="jobs must be a whole number >= 0"):
        run_batch(_pid_task, [("a", ("a",))], jobs=jobs, progress=False)


# 2. estimate(..., band=LEVEL), the twin of --band.

def test_estimate_takes_the_band_level(sim):
    wide = baroinv.estimate(sim, "algebraic")
    half = baroinv.estimate(sim, "algebraic", band=0.5)
    assert wide.extra["band"]["level"] == pytest.approx(0.9)
    assert half.extra["band"]["level"] == pytest.approx(0.5)
    width = {e.extra["band"]["level"]: np.median(e.bands["Psp_hi"] - e.bands["Psp_lo"])
             for e in (wide, half)}
    assert 0 < width[0.5] < width[0.9]
    assert not baroinv.estimate(sim, "algebraic", band=0).bands


def test_estimate_band_on_the_ocp(sim):
    est = baroinv.estimate(sim, "ocp", band=0.5)
    assert est.ok, est.message
    assert est.extra["band"]["level"] == pytest.approx(0.5)
    assert np.all(est.bands["P_lo"] <= est.bands["P_hi"])


def test_estimate_band_is_refused_where_there_is_none(sim):
    with pytest.raises(ValueError, match="method 'static' computes no credible band"):
        baroinv.estimate(sim, "static", band=0.5)
    with pytest.raises(ValueError, match=r"in \[0, 1\)"):
        baroinv.estimate(sim, "algebraic", band=1.5)
    with pytest.raises(ValueError, match="once"):
        baroinv.estimate(sim, "algebraic", band=0.5, level=0.8)


# 3. The amortized network outside its training prior: a FAILED estimate, not an exception.

def test_amortized_outside_its_prior_is_a_failed_estimate(sim):
    from baroinv.neural.amortized_checkpoint import shipped_weights

    if not shipped_weights().is_file():
        pytest.skip("no shipped amortized weights")
    for method in ("piisne", "piisne_amortized"):
        est = baroinv.estimate(sim, method, params=baroinv.Parameters(H0_bpm=150.0))
        assert est.status == baroinv.Status.FAILED
        assert est.method == method
        assert "outside the amortized network's training prior" in est.message
        assert "H0_bpm = 150" in est.message
        assert est.t.size == sim.t.size and np.all(np.isnan(est.P))


# 4. metrics of a variable the recording has no truth for: a KeyError that says so.

def test_metrics_without_truth_say_why(real, sim, tmp_path):
    est = baroinv.estimate(real, "static")
    assert "H" in est.metrics and "Psp" not in est.metrics
    assert est.metrics.get("Psp") is None
    with pytest.raises(KeyError, match="the recording has no Psp truth") as info:
        est.metrics["Psp"]
    assert "\n" not in str(info.value) and not str(info.value).startswith("'")
    with pytest.raises(KeyError, match="not a scored variable"):
        est.metrics["psp"]
    scored = baroinv.estimate(sim, "static")
    assert scored.metrics["Psp"]["smape"] > 0
    baroinv.save(est, tmp_path, "real")
    written = json.loads((tmp_path / "real.json").read_text())
    assert type(written["metrics"]) is dict and set(written["metrics"]) == {"H"}
    again = baroinv.load_estimate(tmp_path, "real")
    with pytest.raises(KeyError, match="no Psp truth"):
        again.metrics["Psp"]


def test_metrics_of_a_failed_estimate_say_nothing_was_scored(sim):
    est = baroinv.estimate(sim, "static")
    est.metrics = {}
    with pytest.raises(KeyError, match="nothing was scored"):
        est.metrics["P"]


# 5. One-line repr; Recording.to_frame().

def test_repr_is_one_line_summary(sim):
    est = baroinv.estimate(sim, "static")
    text = repr(est)
    assert "\n" not in text and len(text) < 200 and "array" not in text
    assert text.startswith("Estimate(name='sim_3_0000', method='static', status=")
    assert f"{sim.t.size} samples, 120 s at 10 Hz" in text
    rec = repr(sim)
    assert "\n" not in rec and len(rec) < 200 and "array" not in rec
    assert rec == f"Recording(name='sim_3_0000', {sim.t.size} samples, 120 s at 10 Hz, with P, Psp)"


def test_recording_to_frame(sim, real):
    df = sim.to_frame()
    assert df.index.name == "t" and list(df.columns) == ["H", "P", "Psp"]
    assert np.array_equal(df.index.to_numpy(), sim.t) and np.array_equal(df["Psp"], sim.Psp)
    assert list(real.to_frame().columns) == ["H"]
    back = baroinv.read_recording(df)
    assert np.array_equal(back.t, sim.t) and np.array_equal(back.P, sim.P)


# 6. Every public function of the API says what it returns.

def test_every_public_function_says_what_it_returns():
    import inspect

    silent = []
    for name in baroinv.__all__:
        obj = getattr(baroinv, name)
        if inspect.isfunction(obj) and obj.__module__ == "baroinv":
            doc = inspect.getdoc(obj) or ""
            if "return" not in doc.lower():
                silent.append(name)
    assert not silent, f"docstrings that do not say what they return: {silent}"


# 7. A recording the estimators accept but whose rate or duration breaks their assumptions.

def test_a_1_hz_recording_warns(sim):
    slow = baroinv.Recording(sim.t[::10], sim.H[::10], name="slow")
    with pytest.warns(baroinv.RecordingWarning, match=r"sampled at 1 Hz, below 3.5 Hz") as got:
        est = baroinv.estimate(slow, "static")
    assert est.ok and len(got) == 1 and "\n" not in str(got[0].message)
    assert got[0].filename == __file__  # points at the caller's line


def test_a_30_s_recording_warns(sim):
    short = sim.slice(0, 301, name="short")
    with pytest.warns(baroinv.RecordingWarning, match=r"30 s long, below 36 s"):
        baroinv.estimate(short, "static")
    with pytest.warns(baroinv.RecordingWarning) as got:
        baroinv.estimate(short, "static", calibrate="rest")
    assert any("60 s calibration window" in str(w.message) for w in got)


def test_a_recording_inside_the_assumptions_does_not_warn(sim):
    assert sim.assumption_problems() == []
    assert sim.assumption_problems(calibration_window_s=60.0) == []
    with warnings.catch_warnings():
        warnings.simplefilter("error", baroinv.RecordingWarning)
        baroinv.estimate(sim, "static", calibrate="rest")


def test_the_warning_limits_are_the_estimators_own():
    from baroinv.baroreflex.estimators import noise, preprocess
    from baroinv.baroreflex.estimators.adaptive import gcv_curve
    from baroinv.baroreflex.estimators.preprocess import PreprocessConfig

    assert recording_module.NOISE_WINDOW_S == noise.WINDOW_S
    assert recording_module.NOISE_WINDOW_MIN_SAMPLES == noise.ORDER + 4
    # the noise estimate at the limit rate spans exactly NOISE_WINDOW_S, below it more
    dt = 1.0 / recording_module.MIN_RATE_HZ
    assert preprocess.odd_window(noise.WINDOW_S, dt, noise.ORDER + 4) * dt == \
        pytest.approx(noise.WINDOW_S, abs=dt)
    assert preprocess.odd_window(noise.WINDOW_S, 1.0, noise.ORDER + 4) * 1.0 > 3 * noise.WINDOW_S
    assert recording_module.SMOOTHING_WINDOW_S == PreprocessConfig().savgol_window_s
    # GCV scores a window only where SMOOTHING_WINDOWS_NEEDED of it fit the recording
    n = recording_module.SMOOTHING_WINDOWS_NEEDED
    H = 70 + np.random.default_rng(0).standard_normal(n * 25)
    assert np.isfinite(gcv_curve(H, 1.0, [25.0], step_s=0.0))[0]
    assert not np.isfinite(gcv_curve(H[:-1], 1.0, [25.0], step_s=0.0))[0]


# 8. cite()

def test_cite_returns_the_paper_and_the_software(capsys):
    text = baroinv.cite()
    assert capsys.readouterr().out == ""
    assert "Physics-Informed Neural Estimation for Autonomic Regulation" in text
    assert "Sara Nour Sadoun" in text and "Laleg-Kirati" in text
    assert f"version {baroinv.__version__}" in text
    assert baroinv.cite(print_it=True) == text
    assert capsys.readouterr().out.strip() == text.strip()
    bib = baroinv.cite("bibtex")
    assert bib.count("@misc{") == 2 and "Sadoun, Sara Nour and" in bib
    with pytest.raises(ValueError, match="style must be"):
        baroinv.cite("apa")


def _cff_values(text: str, key: str) -> list[str]:
    """Every value of ``key`` in a CITATION.cff, quoted or folded (``>-``) ones included."""
    lines, out = text.splitlines(), []
    for i, line in enumerate(lines):
        k, sep, value = line.strip().lstrip("- ").partition(":")
        if k != key or not sep:
            continue
        value = value.strip()
        if value in (">-", ">", "|"):
            indent = len(line) - len(line.lstrip())
            folded = []
            for nxt in lines[i + 1:]:
                if len(nxt) - len(nxt.lstrip()) <= indent:
                    break
                folded.append(nxt.strip())
            value = " ".join(folded)
        out.append(value.strip("\"'"))
    return out


def test_cite_says_what_citation_cff_says():
    cff = (ROOT / "CITATION.cff").read_text(encoding="utf-8")
    text = baroinv.cite()
    titles = _cff_values(cff, "title")
    assert len(titles) == 2
    families, givens = _cff_values(cff, "family-names"), _cff_values(cff, "given-names")
    assert len(families) == len(givens) == 5
    for value in titles + [f"{g} {f}" for g, f in zip(givens, families, strict=True)]:
        assert value in text
    assert _cff_values(cff, "version") == [baroinv.__version__]
    for key in ("date-released", "license", "name"):
        assert all(v in text for v in _cff_values(cff, key)), key


# 9. Atomic writes fsync the file before the rename and the folder after.

def test_atomic_writes_fsync_file_then_folder(tmp_path, monkeypatch):
    events = []
    real_fsync, real_replace = os.fsync, os.replace

    def fsync(fd):  # the inode flushed: a rename keeps it, so it names the final file
        events.append(("fsync", os.fstat(fd).st_ino))
        real_fsync(fd)

    def replace(src, dst):
        events.append(("replace", os.stat(src).st_ino))
        real_replace(src, dst)

    monkeypatch.setattr(os, "fsync", fsync)
    monkeypatch.setattr(os, "replace", replace)
    target = tmp_path / "sub" / "result.json"
    atomic.write_text_atomic(target, '{"done": true}\n')
    assert target.read_text() == '{"done": true}\n'
    assert [k for k, _ in events] == ["fsync", "replace", "fsync"], events
    assert events[0][1] == events[1][1] == target.stat().st_ino  # the data, before the rename
    assert events[2][1] == target.parent.stat().st_ino  # then the folder holding the new name
    events.clear()
    with atomic.atomic_path(tmp_path / "fig.png") as tmp, open(tmp, "wb") as fh:
        fh.write(b"x" * 100)  # a caller that writes by its own means, e.g. savefig
    assert [k for k, _ in events] == ["fsync", "replace", "fsync"]
    assert (tmp_path / "fig.png").read_bytes() == b"x" * 100


def test_atomic_writes_leave_no_partial_file(tmp_path):
    target = tmp_path / "r.csv"
    target.write_text("old\n")

    class Boom(Exception):
        pass

    with pytest.raises(Boom), atomic.atomic_path(target) as tmp:
        tmp.write_text("half a fi")
        raise Boom
    assert target.read_text() == "old\n"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.csv"]
    atomic.write_csv_atomic(tmp_path / "new.csv", ["a", "b"], [[1, 2], [3, 4]], ["%d", "%d"])
    assert (tmp_path / "new.csv").read_text() == "a,b\n1,3\n2,4\n"
    mode = (tmp_path / "new.csv").stat().st_mode & 0o777
    assert mode == 0o666 & ~atomic.current_umask()


def test_a_failed_fsync_leaves_no_file(tmp_path, monkeypatch):
    def fsync(fd):
        raise OSError(5, "Input/output error")

    monkeypatch.setattr(os, "fsync", fsync)
    with pytest.raises(OSError, match="Input/output error"):
        atomic.write_text_atomic(tmp_path / "x.json", "{}\n")
    assert list(tmp_path.iterdir()) == []



def test_solve_and_check_say_when_a_recording_breaks_the_estimators_assumptions(tmp_path):
    import json

    from baroinv.cli import main

    t = np.arange(0.0, 30.0, 1.0)  # 1 Hz for 30 s
    path = tmp_path / "slow.csv"
    path.write_text("t,H\n" + "\n".join(f"{x:g},{72 + np.sin(x / 5):.3f}" for x in t) + "\n")
    out = tmp_path / "out"
    assert main(["solve", str(path), "--method", "static", "--out", str(out), "--jobs", "0",
                 "--no-progress"]) == 0
    diag = json.loads((out / "slow.json").read_text())
    assert any("below 3.5 Hz" in w for w in diag["assumption_warnings"])
    assert "below 3.5 Hz" in diag["message"]
