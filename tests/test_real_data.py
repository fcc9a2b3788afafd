"""Readers, extraction and calibration on the shared real recordings (skipped without them)."""

import json

import numpy as np
import pytest
from baroinv.baroreflex.data.extract import clean_beats, heart_rate_on_grid, uniform_grid
from baroinv.baroreflex.data.readers import list_sources, read_sources
from baroinv.baroreflex.data.recording import Recording, RecordingError
from baroinv.baroreflex.run.calibration import (
    Calibration,
    band_H0_interval,
    calibrate,
    cuff_readings,
)
from baroinv.baroreflex.run.ingest import ingest


def test_beat_rule_rejects_ectopic_and_out_of_range_intervals():
    rr = np.full(60, 0.8)
    rr[20] = 0.45  # premature beat
    rr[21] = 1.15  # compensatory pause
    rr[40] = 2.5  # missed detection, out of range
    beats = np.concatenate([[0.0], np.cumsum(rr)])
    b = clean_beats(beats)
    assert b.report["rejected_out_of_range"] == 1
    assert b.report["rejected_ectopic_or_missed"] == 2
    grid = uniform_grid(1.0, 40.0, 5.0)
    np.testing.assert_allclose(heart_rate_on_grid(b, grid), 75.0)


def test_beat_csv_and_errors(tmp_path):
    f = tmp_path / "beats.csv"
    f.write_text("beat_time\n" + "\n".join(f"{0.8 * k:.3f}" for k in range(100)))
    (raw,) = read_sources(f)
    rec, rep = ingest(raw)
    np.testing.assert_allclose(rec.H, 75.0, atol=1e-6)
    assert rep["accepted_intervals"] == 99
    g = tmp_path / "rr.csv"
    g.write_text("rr_ms\n" + "\n".join("800" for _ in range(100)))
    np.testing.assert_allclose(ingest(read_sources(g)[0])[0].H, 75.0, atol=1e-6)
    bad = tmp_path / "what.csv"
    bad.write_text("a,b\n1,2\n")
    with pytest.raises(RecordingError, match="beat_time column"):
        read_sources(bad)
    with pytest.raises(RecordingError, match="unknown format"):
        (tmp_path / "x.xyz").write_text("")
        read_sources(tmp_path / "x.xyz")


def test_every_shared_format_ingests_with_agreement(shared_data):
    cases = [shared_data / "valsalva_ncsu" / "Subject_5.mat",
             shared_data / "cves_crsidlab" / "c0154.mat",
             shared_data / "posture_12726" / "12726.hea",
             shared_data / "stress_predict" / "S03"]
    for path in cases:
        (raw,) = read_sources(path)
        rec, rep = ingest(raw, fs=5.0)
        assert rec.sampling_rate == pytest.approx(5.0)
        assert 30 < np.median(rec.H) < 130, rep
        agree = rep.get("agreement_with_recorder_hr_bpm") or rep.get(
            "agreement_with_reference_beats_bpm")
        if raw.fmt in ("labchart", "crsidlab"):
            assert agree["median_abs_diff"] <= 2.0, rep  # the criterion
            assert rec.P is not None and 40 < np.median(rec.P) < 140
        json.dumps(rep)  # the report is plain data


def test_description_only_headers_are_skipped(shared_data):
    names = [p.name for p in list_sources(shared_data / "cves_crsidlab")]
    assert "s0184-head-up-tiltm.hea" not in names and "c0044.mat" in names


def test_calibration_recovers_H0_and_DeltaV_on_simulated_data(params):
    from baroinv.baroreflex.data.synthetic import SyntheticConfig, generate

    true = params.with_(H0_bpm=90.0, DeltaV=70.0)
    rec = next(generate(1, seed=61, config=SyntheticConfig(duration_s=300, fs_hz=5),
                        params=true))
    q, info = calibrate(rec, params, Calibration("bp", 60.0))
    assert info["reference_rms_mmHg"] < 1.0
    assert q.DeltaV == pytest.approx(70.0, rel=0.1) and q.H0_bpm == pytest.approx(90.0, abs=5)
    q3, _ = calibrate(rec, params, Calibration("bp", 60.0),
                      reference=cuff_readings(rec, [10, 30, 50]))
    assert q3.DeltaV == pytest.approx(70.0, rel=0.15)


def test_rest_rule_and_band_interval(params):
    t = np.arange(0.0, 120.0, 0.2)
    rec = Recording(t, np.full(t.size, 65.0))
    q, info = calibrate(rec, params, Calibration("rest", 60.0))
    assert q.H0_bpm == pytest.approx(65.0 + 7.17, abs=0.05)
    assert "depend on" in info["note"]
    lo, hi = band_H0_interval(rec, params)
    assert lo == pytest.approx(65 - 29.647, abs=0.01) and hi == pytest.approx(65 + 41.294,
                                                                             abs=0.01)
