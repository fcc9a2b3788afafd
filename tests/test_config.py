"""The config schema: unknown names, wrong types, non-finite or negative numbers are errors."""

import numpy as np
import pytest
from baroinv.baroreflex.config import ConfigError, check_sections, from_mapping
from baroinv.baroreflex.data.recording import Recording, write_recording_csv
from baroinv.baroreflex.estimators.preprocess import PreprocessConfig

from baroinv.cli import main


@pytest.fixture(scope="module")
def rec_csv(tmp_path_factory):
    path = tmp_path_factory.mktemp("rec") / "r.csv"
    t = np.arange(300) * 0.2
    write_recording_csv(Recording(t, 75 + 3 * np.sin(t / 5), name="r"), path)
    return path


BAD = [  # (command, config text, what the one line must name)
    ("check", "[algebriac.margins]\neps_sat = 0.02\n", "unknown section [algebriac]"),
    ("check", "H0_bpm = 90.0\n", "top-level key 'H0_bpm' is not a section"),
    ("check", "[params]\nH0_bpm = true\n", "[params] H0_bpm: expected a number"),
    ("check", "[params]\nH0_bpm = inf\n", "[params] H0_bpm: inf is not a finite"),
    ("check", "[params]\nDeltaV = nan\n", "[params] DeltaV: nan is not a finite"),
    ("check", "[algebraic.preprocess]\nsavgol_window_s = -4.0\n",
     "[algebraic] preprocess.savgol_window_s: -4.0 is negative"),
    ("check", "[algebraic.preprocess]\nsavgol_order = \"3\"\n",
     "preprocess.savgol_order: expected an integer"),
    ("check", "[algebraic.preprocess]\nfs_hz = \"5\"\n", "preprocess.fs_hz: expected a number"),
    ("check", "[algebraic.preprocess]\nfs_hz = -5.0\n", "preprocess.fs_hz: -5.0 is negative"),
    ("check", "[algebraic.preprocess]\ndespike = 1\n", "despike: expected true or false"),
    ("check", "[algebraic.preprocess]\nsavgol_window = 3.0\n", "no setting named 'savgol_window'"),
    ("check", "[algebraic.margins]\neps_deg = 10.0\n", "eps_deg = 10 leaves A_stab empty"),
    ("solve", "ocp = 5\n", "top-level key 'ocp' is not a section"),
    ("solve", "[ocp.solver]\nmax_iter = \"200\"\n", "[ocp] solver.max_iter: expected an integer"),
    ("solve", "[ocp.solver]\nmax_iter = 1.5\n", "[ocp] solver.max_iter: expected an integer"),
    ("solve", "[ocp.problem.margins]\neps_deg = 10.0\n",
     "[ocp] problem.margins.eps_deg = 10 leaves A_stab"),
    ("solve", "[ocp]\nmax_iter = 200\n", "did you mean solver.max_iter?"),
    ("solve", "[ocp.marginz]\neps_deg = 1.0\n", "no setting named 'marginz'"),
    ("stability", "[stability]\nn_eps_sat = 0\n", "n_eps_sat must be >= 2"),
    ("stability", "[stability.bounds]\nT = -8.0\n", "[stability] bounds.T: -8.0 is negative"),
    ("stability", "[stability.bounds]\nT = 0.0\n", "T must be > 0"),
    ("stability", "[stability]\neps_sat_range = [0.1]\n", "eps_sat_range: expected 2 values"),
    ("train", "[piisne_train]\nbatch_size = 0\n", "batch_size must be >= 1"),
    ("train", "[piisne_train]\nadam_lr = -0.01\n", "adam_lr: -0.01 is negative"),
    ("train", "[piisne_train]\nadam_lr = 0.0\n", "adam_lr must be > 0"),
    ("train", "[piisne_train.margins]\neps_deg = 10.0\n", "leaves A_stab empty"),
]


@pytest.mark.parametrize("command, text, expected", BAD)
def test_bad_config_is_one_line_naming_the_key(tmp_path, capsys, rec_csv, command, text,
                                               expected):
    cfg = tmp_path / "c.toml"
    cfg.write_text(text)
    argv = {"check": ["check", str(rec_csv)],
            "solve": ["solve", str(rec_csv), "--method", "ocp", "--out", str(tmp_path / "o")],
            "stability": ["stability", "--out", str(tmp_path / "o")],
            "train": ["train", str(rec_csv), "--out", str(tmp_path / "m.pt")]}[command]
    assert main([*argv, "--config", str(cfg)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and expected in err[0], err
    assert not (tmp_path / "m.pt").exists()
    assert not [p for p in (tmp_path / "o").glob("*") if not p.name.startswith(".")]


def test_config_path_that_is_a_folder_binary_or_fifo(tmp_path, capsys, rec_csv):
    import os

    binary = tmp_path / "b.toml"
    binary.write_bytes(bytes(range(256)) * 4)
    fifo = tmp_path / "f.toml"
    os.mkfifo(fifo)
    for path, expected in ((tmp_path, "is a folder"), (binary, "not a UTF-8"),
                           (fifo, "not a regular file")):
        assert main(["check", str(rec_csv), "--config", str(path)]) == 1
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and expected in err[0], err


def test_good_values_pass_and_keep_their_types():
    cfg = from_mapping(PreprocessConfig, {"savgol_window_s": 16, "fs_hz": 5, "despike": False})
    assert cfg.savgol_window_s == 16.0 and isinstance(cfg.savgol_window_s, float)
    assert cfg.fs_hz == 5.0 and cfg.despike is False
    check_sections({"params": {}, "ocp": {"margins": {}}}, ["params", "ocp"])
    with pytest.raises(ConfigError, match="unknown section"):
        check_sections({"oc": {}}, ["params", "ocp"])


def test_every_documented_section_loads(tmp_path):
    """The training sections and every registered method's section are accepted."""
    from baroinv.baroreflex.config import from_mapping
    from baroinv.baroreflex.estimators import registry as methods
    from baroinv.neural.windowed_train import AmortizedConfig

    from baroinv.cli import load_config

    path = tmp_path / "c.toml"
    sections = ["[amortized_train]\nsteps = 7\n[amortized_train.data]\nn_recordings = 9\n"]
    sections += [f"[{m.section}]\n" for m in methods.all_methods()]
    path.write_text("\n".join(sections))
    config = load_config(str(path))
    cfg = from_mapping(AmortizedConfig, config["amortized_train"])
    assert cfg.steps == 7 and cfg.data.n_recordings == 9
    assert {"static", "ukf", "piisne_amortized"} <= set(config)
