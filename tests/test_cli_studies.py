"""The study commands end to end, on small inputs."""

import csv
import json

import numpy as np
from baroinv.baroreflex.data.recording import write_recording_csv
from baroinv.baroreflex.data.synthetic import SyntheticConfig, generate

from baroinv.cli import main


def test_ingest_beat_csv_and_report(tmp_path, capsys):
    src = tmp_path / "beats.csv"
    src.write_text("beat_time\n" + "\n".join(f"{0.75 * k:.3f}" for k in range(200)))
    bad = tmp_path / "bad.csv"
    bad.write_text("x,y\n1,2\n")
    out = tmp_path / "out"
    assert main(["ingest", str(src), str(bad), "--out", str(out), "--no-progress"]) == 1
    text = capsys.readouterr().out
    assert "1 done" in text and "1 failed" in text and "beat_time column" in text
    rep = json.loads((out / "beats.ingest.json").read_text())
    assert rep["accepted_intervals"] == 199
    assert main(["check", str(out / "beats.csv")]) == 0


def test_stability_command_writes_its_files(tmp_path):
    cfg = tmp_path / "s.toml"
    cfg.write_text("[stability]\nn_eps_sat = 6\nn_eps_deg = 6\nn_pairs = 40\n"
                   "n_sensitivity = 30\nn_monte_carlo = 20\n")
    out = tmp_path / "st"
    assert main(["stability", "--out", str(out), "--config", str(cfg)]) == 0
    for name in ("ch_grid.csv", "empirical.csv", "sensitivity.csv", "summary.json",
                 "ch_surface.png", "ch_uncertainty.png", "empirical.png"):
        assert (out / name).exists(), name
    rows = list(csv.DictReader(open(out / "ch_grid.csv")))
    assert len(rows) == 36 and any(r["C_H"] == "" for r in rows)  # empty A_stab cells
    pairs = list(csv.DictReader(open(out / "empirical.csv")))
    assert all(float(r["actual"]) <= float(r["bound"]) for r in pairs)
    summary = json.loads((out / "summary.json").read_text())
    assert summary["empirical"]["violations"] == 0


def test_validate_bp_on_simulated_pressure(tmp_path, params):
    true = params.with_(H0_bpm=92.0, DeltaV=60.0)
    rec = next(generate(1, seed=81, config=SyntheticConfig(duration_s=240, fs_hz=5,
                                                           noise_bpm=0.5), params=true))
    path = tmp_path / "r.csv"
    write_recording_csv(rec, path)
    out = tmp_path / "v"
    assert main(["validate-bp", str(path), "--out", str(out), "--method", "algebraic"]) == 0
    all_rows = list(csv.DictReader(open(out / "validation.csv")))
    rows = {r["variant"]: r for r in all_rows if r["recording"] == "r"}
    assert float(rows["calibrated 60 s"]["smape"]) < float(rows["nominal"]["smape"])
    assert float(rows["calibrated 60 s"]["smape"]) < 0.01
    assert np.isfinite(float(rows["calibrated 3 cuffs"]["smape"]))
    # the constant baseline sits beside every method, per recording and pooled
    const = rows["constant at calibration mean"]
    assert float(rows["calibrated 60 s"]["mad_mmHg"]) < float(const["mad_mmHg"])
    pooled = {r["variant"] for r in all_rows if r["recording"].startswith("pooled")}
    assert pooled == set(rows)
    assert (out / "r.png").exists() and (out / "bland_altman.png").exists()
    assert "mean diff ± SD" in (out / "validation.md").read_text()


def test_validate_bp_draws_events_without_failing(tmp_path, params):
    from baroinv.baroreflex.data.events import write_events_csv

    rec = next(generate(1, seed=82, config=SyntheticConfig(duration_s=150, fs_hz=5),
                        params=params))
    path = tmp_path / "e.csv"
    write_recording_csv(rec, path)
    write_events_csv([(90.0, "tilt up")], tmp_path / "e.events.csv")
    assert main(["validate-bp", str(tmp_path), "--out", str(tmp_path / "v"),
                 "--method", "algebraic"]) == 0
    assert (tmp_path / "v" / "e.png").exists()
