"""Review findings on ingest, the WFDB reader, Calibration and validate-bp (issues 13, 14)."""

import numpy as np
import pytest
from baroinv.baroreflex.data.readers import read_sources
from baroinv.baroreflex.data.recording import Recording, write_recording_csv
from baroinv.baroreflex.run.calibration import Calibration
from baroinv.baroreflex.run.ingest import ingest

from baroinv.cli import main


def test_rr_s_csv_ingests(tmp_path):
    f = tmp_path / "rr.csv"
    f.write_text("rr_s\n" + "\n".join("0.8" for _ in range(100)))
    rec, rep = ingest(read_sources(f)[0])
    np.testing.assert_allclose(rec.H, 75.0, atol=1e-6)
    assert rep["accepted_intervals"] == 100  # 100 intervals from 101 beats


def _write_wfdb(tmp_path, beats_s, fs=250, events=None):
    import wfdb

    rec = tmp_path / "rec"
    (tmp_path / "rec.hea").write_text(f"rec 0 {fs} {int(beats_s[-1] * fs) + fs}\n")
    wfdb.wrann("rec", "wqrs", np.round(np.asarray(beats_s) * fs).astype(int),
               symbol=["N"] * len(beats_s), fs=fs, write_dir=str(tmp_path))
    if events:
        t, notes = zip(*events, strict=True)
        wfdb.wrann("rec", "anI", np.round(np.asarray(t) * fs).astype(int),
                   symbol=['"'] * len(t), aux_note=list(notes), fs=fs, write_dir=str(tmp_path))
    return rec.with_suffix(".hea")


def test_wfdb_reader_records_the_beat_annotator(tmp_path):
    hea = _write_wfdb(tmp_path, 0.8 * np.arange(1, 200), events=[(30.0, "Start tilt")])
    (raw,) = read_sources(hea)
    assert raw.metadata["annotator"] == "wqrs"


def test_calibration_mode_is_validated():
    for mode in ("none", "rest", "bp"):
        assert Calibration(mode).mode == mode
    with pytest.raises(ValueError, match="mode"):
        Calibration("bpp")
    with pytest.raises(ValueError, match="window"):
        Calibration("bp", window_s=0.0)


def test_validate_bp_without_pressure_is_one_clean_line(tmp_path, capsys):
    t = np.arange(0, 120, 0.2)
    path = tmp_path / "h.csv"
    write_recording_csv(Recording(t, 70 + np.sin(t / 10)), path)
    assert main(["validate-bp", str(path), "--out", str(tmp_path / "v"),
                 "--method", "algebraic"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "pressure" in err[0]


def test_validate_bp_labels_the_actual_window(tmp_path, params):
    import csv

    from baroinv.baroreflex.data.synthetic import SyntheticConfig, generate

    rec = next(generate(1, seed=81, config=SyntheticConfig(duration_s=200, fs_hz=5),
                        params=params.with_(H0_bpm=92.0, DeltaV=60.0)))
    path = tmp_path / "r.csv"
    write_recording_csv(rec, path)
    out = tmp_path / "v"
    assert main(["validate-bp", str(path), "--out", str(out), "--method", "algebraic",
                 "--calibration-window", "45"]) == 0
    variants = {r["variant"] for r in csv.DictReader(open(out / "validation.csv"))}
    assert "calibrated 45 s" in variants and "calibrated 60 s" not in variants


def test_validate_bp_agreement_metrics_are_exact_on_a_shifted_copy():
    from baroinv.comparisons.studies.validate_bp import agreement

    t = np.arange(0.0, 120.0, 0.2)
    P = 90 + 8 * np.sin(2 * np.pi * t / 40)
    a = agreement(t, P, P + 3.0)
    assert a["mad_mmHg"] == pytest.approx(3.0) and a["mean_diff_mmHg"] == pytest.approx(3.0)
    assert a["sd_diff_mmHg"] == pytest.approx(0.0, abs=1e-9)
    assert a["r_changes"] == pytest.approx(1.0)
    b = agreement(t, P, 2 * P.mean() - P)  # mirrored: moves the wrong way
    assert b["r_changes"] == pytest.approx(-1.0)
    assert np.isnan(agreement(t, P, np.full_like(P, 90.0))["r_changes"])
