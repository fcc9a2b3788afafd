"""Absolute time survives every file: a recording whose t is unix epoch seconds (1.7e9, ms
resolution, as wearables export it) comes back from the recording CSV and from the estimate
CSV with the same, strictly increasing times."""

import numpy as np
from baroinv.baroreflex.data.recording import Recording, read_recording_csv, write_recording_csv
from baroinv.baroreflex.run.estimate_files import read_estimate

EPOCH_S = 1.7e9 + 0.123  # a unix time with a millisecond part


def epoch_recording(n=1501, fs=5.0) -> Recording:
    t = EPOCH_S + np.arange(n) / fs
    H = 72.0 + 3.0 * np.sin(2 * np.pi * 0.05 * (t - t[0]))
    return Recording(t, H, name="epoch")


def test_the_recording_csv_keeps_epoch_seconds(tmp_path):
    rec = epoch_recording()
    write_recording_csv(rec, tmp_path / "epoch.csv")
    back = read_recording_csv(tmp_path / "epoch.csv")
    assert np.all(np.diff(back.t) > 0)
    assert np.max(np.abs(back.t - rec.t)) < 1e-5


def test_solve_keeps_epoch_seconds_in_the_estimate(tmp_path):
    from baroinv.cli import main

    rec = epoch_recording()
    write_recording_csv(rec, tmp_path / "epoch.csv")
    out = tmp_path / "out"
    assert main(["solve", str(tmp_path / "epoch.csv"), "--method", "static", "--out", str(out),
                 "--jobs", "0", "--no-progress"]) == 0
    est = read_estimate(out, "epoch")
    assert np.all(np.diff(est.t) > 0), "times collapsed in the estimate CSV"
    assert np.max(np.abs(est.t - rec.t[:est.t.size])) < 1e-5
