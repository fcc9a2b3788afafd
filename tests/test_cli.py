import json
import subprocess
import sys

import pytest

import baroinv
from baroinv.cli import build_parser, main


@pytest.fixture(scope="module")
def sim_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("sim")
    assert main(["simulate", "--n", "3", "--seed", "4", "--out", str(out), "--duration", "60",
                 "--fs", "5", "--noise-bpm", "1", "--no-progress"]) == 0
    return out


def test_simulate_writes_recordings_and_manifest(sim_dir):
    manifest = json.loads((sim_dir / "manifest.json").read_text())
    assert manifest["n"] == 3 and manifest["settings"]["fs_hz"] == 5.0
    assert manifest["settings"]["noise_bpm"] == 1.0 and len(manifest["recordings"]) == 3
    names = sorted(p.stem for p in sim_dir.glob("*.csv"))
    assert names == [r["name"] for r in manifest["recordings"]]
    header = (sim_dir / f"{names[0]}.csv").read_text().splitlines()[0]
    assert header == "t,H,P,Psp"


def test_solve_folder_carries_on_past_a_bad_recording(sim_dir, tmp_path, capsys):
    inputs = tmp_path / "in"
    inputs.mkdir()
    for p in sim_dir.glob("*.csv"):
        (inputs / p.name).write_text(p.read_text())
    (inputs / "broken.csv").write_text("t,H\n0,80\n0.2,abc\n" + "\n".join(
        f"{0.2 * i:.1f},80" for i in range(2, 30)))
    out = tmp_path / "out"
    code = main(["solve", str(inputs), "--out", str(out), "--jobs", "2", "--no-progress"])
    text = capsys.readouterr().out
    assert code == 1
    assert "3 done, 0 skipped (already done), 1 failed" in text
    assert "FAILED broken:" in text and "row 3: column H: 'abc' is not a number" in text
    assert not (out / "broken.csv").exists() and not (out / "broken.json").exists()
    diag = json.loads(next(out.glob("sim_*.json")).read_text())
    for key in ("method", "status", "message", "seconds", "iterations", "admissibility",
                "metrics"):
        assert key in diag
    assert diag["metrics"]["Psp"]["smape"] < 0.05  # 60 s: mostly filter edges
    csv_header = next(out.glob("sim_*.csv")).read_text().splitlines()[0]
    assert csv_header == "t,H,P,Psp,s,Y,D,flags,P_lo,P_hi,Psp_lo,Psp_hi"
    # resume: finished results are skipped, --force redoes them
    (inputs / "broken.csv").unlink()  # the workers were the first run's; these two need none
    assert main(["solve", str(inputs), "--out", str(out), "--jobs", "0", "--no-progress"]) == 0
    assert "0 done, 3 skipped" in capsys.readouterr().out
    assert main(["solve", str(inputs), "--out", str(out), "--force", "--jobs", "0",
                 "--no-progress"]) == 0
    assert "3 done, 0 skipped" in capsys.readouterr().out


def test_single_bad_file_one_line_error_nonzero_exit_no_output(tmp_path):
    bad = tmp_path / "hz.csv"
    bad.write_text("t,H\n" + "\n".join(f"{0.2 * i:.1f},1.3" for i in range(30)))
    out = tmp_path / "out"
    proc = subprocess.run([sys.executable, "-m", "baroinv", "solve", str(bad), "--out",
                           str(out), "--no-progress"], capture_output=True, text=True)
    assert proc.returncode == 1
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and str(bad) in lines[0] and "looks like Hz" in lines[0]
    assert "Traceback" not in proc.stderr
    assert not out.exists() or not [p for p in out.iterdir() if p.name != ".baroinv.lock"]


def test_check_prints_report_and_fails_on_unreadable(sim_dir, tmp_path, capsys):
    assert main(["check", str(sim_dir)]) == 0
    assert "inside C_LI 100.0 %" in capsys.readouterr().out
    bad = tmp_path / "empty.csv"
    bad.write_text("")
    assert main(["check", str(bad)]) == 1
    assert "file is empty" in capsys.readouterr().err


def test_solve_plot_writes_png(sim_dir, tmp_path):
    one = next(sim_dir.glob("*.csv"))
    out = tmp_path / "o"
    assert main(["solve", str(one), "--out", str(out), "--plot", "--no-progress"]) == 0
    png = out / f"{one.stem}.png"
    assert png.exists() and png.read_bytes()[:4] == b"\x89PNG"


def test_config_file_is_used_and_recorded(sim_dir, tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[params]\nDeltaV = 55.0\n[algebraic.preprocess]\nsavgol_window_s = 8.0\n")
    one = next(sim_dir.glob("*.csv"))
    out = tmp_path / "o"
    assert main(["solve", str(one), "--out", str(out), "--config", str(cfg), "--jobs", "0",
                 "--no-progress"]) == 0
    diag = json.loads((out / f"{one.stem}.json").read_text())
    assert diag["params"]["DeltaV"] == 55.0
    assert diag["config"]["preprocess"]["savgol_window_s"] == 8.0


def test_bad_config_is_a_clear_error(tmp_path, sim_dir, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[algebraic.preprocess]\nsavgol_windw_s = 8.0\n")
    assert main(["solve", str(sim_dir), "--out", str(tmp_path / "o"), "--config",
                 str(cfg)]) == 1
    assert "no setting named 'savgol_windw_s'" in capsys.readouterr().err


def test_every_command_has_help():
    parser = build_parser()
    commands = parser._subparsers._group_actions[0].choices
    for name in commands:
        with pytest.raises(SystemExit) as info:
            parser.parse_args([name, "--help"])
        assert info.value.code == 0


def test_console_script_help():
    proc = subprocess.run([sys.executable, "-m", "baroinv", "--help"], capture_output=True,
                          text=True)
    assert proc.returncode == 0 and "simulate" in proc.stdout and "solve" in proc.stdout
    version = subprocess.run([sys.executable, "-m", "baroinv", "--version"],
                             capture_output=True, text=True)
    assert version.returncode == 0 and version.stdout.strip() == f"baroinv {baroinv.__version__}"


def test_each_error_is_printed_once(tmp_path, capsys):
    bad = tmp_path / "in" / "bad.csv"
    bad.parent.mkdir()
    bad.write_text("t,H\n0,70\n1,nan\n")
    good = tmp_path / "in" / "good.csv"
    good.write_text("t,H\n" + "\n".join(f"{k},{70 + k % 3}" for k in range(60)) + "\n")
    problem = "column H is nan"
    for argv in (["solve", str(bad), "--out", str(tmp_path / "o1")],
                 ["solve", str(bad.parent), "--out", str(tmp_path / "o2"), "--jobs", "1"],
                 ["check", str(bad.parent)]):
        assert main([*argv, "--no-progress"] if argv[0] == "solve" else argv) == 1
        out = capsys.readouterr()
        assert (out.out + out.err).count(problem) == 1, (argv, out)


def test_solve_carries_ingest_time_and_draws_events(tmp_path):
    import json

    rec = tmp_path / "in" / "r.csv"
    rec.parent.mkdir()
    rec.write_text("t,H\n" + "\n".join(f"{k * 0.2:.1f},{75 + (k // 50) % 3}" for k in range(600))
                   + "\n")
    (tmp_path / "in" / "r.events.csv").write_text("t,label\n30,tilt start\n90,tilt end\n")
    (tmp_path / "in" / "r.ingest.json").write_text(json.dumps(
        {"time": {"start_unix_s": 1.7e9, "t_offset_s": 12.5}}))
    out = tmp_path / "out"
    assert main(["solve", str(rec), "--out", str(out), "--plot", "--format", "svg",
                 "--no-progress"]) == 0
    diag = json.loads((out / "r.json").read_text())
    assert diag["time"] == {"start_unix_s": 1.7e9, "t_offset_s": 12.5}
    svg = (out / "r.svg").read_text()
    assert "tilt start" in svg and not (out / "r.png").exists()
    from baroinv.baroreflex.run.plotting import save_figure, subplots

    fig, _ = subplots(figsize=(2, 2))  # --format was that command's alone
    save_figure(fig, tmp_path / "next.png")
    assert (tmp_path / "next.png").exists() and not (tmp_path / "next.svg").exists()
