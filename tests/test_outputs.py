"""Output locations: inputs are never written, a folder is locked, stale temporaries go."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from baroinv.baroreflex.data.recording import Recording, write_recording_csv
from baroinv.baroreflex.run.outputs import (
    OutputError,
    claim_output_dir,
    claim_output_file,
)

from baroinv.cli import main


def _recording(path, n=60):
    t = np.arange(n) * 0.2
    write_recording_csv(Recording(t, 75 + 3 * np.sin(t / 3), name=path.stem), path)
    return path.read_text()


def test_solve_into_its_input_folder_is_refused_and_inputs_are_untouched(tmp_path, capsys):
    before = _recording(tmp_path / "a.csv")
    assert main(["solve", str(tmp_path), "--out", str(tmp_path), "--no-progress"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "inputs are never written" in err[0]
    assert (tmp_path / "a.csv").read_text() == before
    assert not (tmp_path / "a.json").exists()


def test_output_folder_holding_an_input_file_is_refused(tmp_path, capsys):
    inner = tmp_path / "sub"
    inner.mkdir()
    before = _recording(inner / "a.csv")
    code = main(["solve", str(inner / "a.csv"), "--out", str(tmp_path), "--no-progress"])
    assert code == 1 and "holds the input" in capsys.readouterr().err
    # through a symlink too
    link = tmp_path.parent / f"{tmp_path.name}_link"
    link.symlink_to(tmp_path)
    assert main(["solve", str(inner / "a.csv"), "--out", str(link), "--no-progress"]) == 1
    assert (inner / "a.csv").read_text() == before


def test_a_recording_sharing_the_estimate_name_is_never_replaced(tmp_path, capsys):
    src = tmp_path / "in"
    out = tmp_path / "out"
    src.mkdir()
    out.mkdir()
    _recording(src / "a.csv")
    other = _recording(out / "a.csv", n=80)
    assert main(["solve", str(src / "a.csv"), "--out", str(out), "--no-progress"]) == 1
    assert "is not an estimate" in capsys.readouterr().err
    assert (out / "a.csv").read_text() == other


@pytest.mark.parametrize("command", [
    ["simulate", "--n", "1", "--duration", "30", "--no-progress"],
    ["solve", "IN", "--no-progress"],
    ["stability"],
    ["compare", "IN", "--methods", "algebraic", "--no-progress"],
    ["validate-bp", "IN", "--method", "algebraic"],
    ["cross-eval", "IN", "--no-progress"],
])
def test_out_that_is_an_existing_file_or_unwritable_is_one_line(tmp_path, capsys, command):
    _recording(tmp_path / "a.csv")
    command = [str(tmp_path / "a.csv") if c == "IN" else c for c in command]
    blocker = tmp_path / "file.txt"
    blocker.write_text("keep me\n")
    for out in (blocker, blocker / "sub"):
        assert main([*command, "--out", str(out)]) == 1
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("baroinv: error: ") and str(blocker) in err[0]
    assert blocker.read_text() == "keep me\n"


@pytest.mark.parametrize("command", [["train", "IN", "--no-progress"],
                                     ["smo-calibrate", "IN"]])
def test_file_output_that_is_a_folder_or_an_input_is_one_line(tmp_path, capsys, command):
    before = _recording(tmp_path / "a.csv")
    command = [str(tmp_path / "a.csv") if c == "IN" else c for c in command]
    for out, why in ((tmp_path, "is a folder"), (tmp_path / "a.csv", "is also an input")):
        assert main([*command, "--out", str(out)]) == 1
        assert why in capsys.readouterr().err
    assert (tmp_path / "a.csv").read_text() == before


def test_a_locked_folder_is_refused_while_the_other_run_holds_it(tmp_path):
    with claim_output_dir(tmp_path / "out"):
        with pytest.raises(OutputError, match="another baroinv run"):
            with claim_output_dir(tmp_path / "out"):
                pass
    with claim_output_dir(tmp_path / "out"):  # released afterwards
        pass
    # a lock held by another process
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time; from baroinv.baroreflex.run.outputs import "
         "claim_output_dir as c\nwith c(sys.argv[1]):\n    print('locked', flush=True); "
         "time.sleep(30)", str(tmp_path / "out")], stdout=subprocess.PIPE, text=True,
        env={**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[1])})
    try:
        assert holder.stdout.readline().strip() == "locked"
        with pytest.raises(OutputError, match="another baroinv run"):
            with claim_output_dir(tmp_path / "out"):
                pass
    finally:
        holder.kill()
        holder.wait()


def test_stale_part_files_of_a_killed_run_are_removed_at_the_next_claim(tmp_path):
    out = tmp_path / "out"
    (out / "estimates" / "ocp").mkdir(parents=True)
    stale = [out / ".a.csv.x1y2.part", out / "estimates" / "ocp" / ".b.json.zz.part"]
    for p in stale:
        p.write_text("half")
    keep = out / "a.part"  # not one of ours: not hidden
    keep.write_text("x")
    with claim_output_dir(out):
        assert not any(p.exists() for p in stale) and keep.exists()
    model_part = tmp_path / ".model.pt.abc.part"
    other_part = tmp_path / ".other.pt.abc.part"
    model_part.write_text("half")
    other_part.write_text("half")
    with claim_output_file(tmp_path / "model.pt"):
        assert not model_part.exists() and other_part.exists()


def test_a_result_is_reused_only_for_the_same_method_config_params_and_input(tmp_path, capsys):
    src, out = tmp_path / "in", tmp_path / "out"
    src.mkdir()
    _recording(src / "a.csv")

    def solve(*extra):
        code = main(["solve", str(src), "--out", str(out), "--jobs", "0", "--no-progress",
                     *extra])
        return code, capsys.readouterr().out

    assert solve()[0] == 0
    key = json.loads((out / "a.json").read_text())["result_key"]
    assert "0 done, 1 skipped" in solve()[1]
    assert "1 done, 0 skipped" in solve("--method", "smo")[1]  # other method: redone
    assert json.loads((out / "a.json").read_text())["method"] == "smo"
    assert "1 done, 0 skipped" in solve()[1]
    cfg = tmp_path / "c.toml"
    cfg.write_text("[algebraic.preprocess]\nsavgol_window_s = 16.0\n")
    assert "1 done, 0 skipped" in solve("--config", str(cfg))[1]  # other config
    assert "0 done, 1 skipped" in solve("--config", str(cfg))[1]
    cfg.write_text("[params]\nH0_bpm = 95.0\n\n[algebraic.preprocess]\nsavgol_window_s = 16.0\n")
    assert "1 done, 0 skipped" in solve("--config", str(cfg))[1]  # other parameters
    _recording(src / "a.csv", n=70)  # the input changed under the same name
    assert "1 done, 0 skipped" in solve("--config", str(cfg))[1]
    _recording(src / "a.csv")  # back to the first content: the first key again
    assert "1 done, 0 skipped" in solve()[1]
    assert json.loads((out / "a.json").read_text())["result_key"] == key
