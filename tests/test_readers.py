"""The readers on small files written to each format, the ingest sanity limits, gaps and events."""

import json
import sys

import numpy as np
import pytest
from baroinv.baroreflex.data.events import read_events_csv
from baroinv.baroreflex.data.readers import RawSource, read_sources
from baroinv.baroreflex.data.recording import RecordingError, read_recording_csv
from baroinv.baroreflex.run.ingest import MAX_RR_IRREGULARITY, ingest

from baroinv.cli import main

START = 1644226061.0  # unix UTC s


def synthetic_ecg(beats_s, fs, duration_s, rng=None):
    """An ECG-like trace: a narrow R wave (Gaussian, 12 ms) at each beat, small noise [mV]."""
    t = np.arange(int(duration_s * fs)) / fs
    x = np.zeros_like(t)
    for b in beats_s:
        near = np.abs(t - b) < 0.08
        x[near] += np.exp(-0.5 * ((t[near] - b) / 0.012) ** 2)
    rng = rng or np.random.default_rng(0)
    return x + 0.01 * rng.standard_normal(t.size)


def write_empatica(folder, hr_offset_s=10.0, gap=(200.0, 230.0)):
    folder.mkdir()
    n = 300
    hr = 70 + 5 * np.sin(np.arange(n) / 30)
    (folder / "HR.csv").write_text(f"{START + hr_offset_s:.6f}\n1.000000\n"
                                   + "\n".join(f"{v:.2f}" for v in hr) + "\n")
    beats = np.arange(5.0, 310.0, 0.85)
    keep = ~((beats > gap[0]) & (beats < gap[1]))  # the E4 rejected these beats
    rows = [f"{b:.6f},{0.85:.6f}" for b, k, prev in zip(beats[1:], keep[1:], keep[:-1],
                                                         strict=True) if k and prev]
    (folder / "IBI.csv").write_text(f"{START:.6f}, IBI\n" + "\n".join(rows) + "\n")
    (folder / "tags.csv").write_text(f"{START + 60:.0f}\n{START + 120:.0f}\n")
    return folder


def test_empatica_folder_hr_and_ibi_sources(tmp_path):
    folder = write_empatica(tmp_path / "E4")
    (raw,) = read_sources(folder)
    rec, rep = ingest(raw)
    # one clock for the folder: HR.csv starts 10 s after IBI.csv
    assert rec.metadata["start_unix_s"] == START
    assert rec.metadata["t_offset_s"] == pytest.approx(10.0)
    assert [e[0] for e in rec.metadata["events"]] == [pytest.approx(50.0), pytest.approx(110.0)]
    assert rep["time"]["first_sample_utc"].startswith("2022-02-07T09:27:51")
    (raw_ibi,) = read_sources(folder, empatica_source="ibi")
    rec_i, rep_i = ingest(raw_ibi)
    np.testing.assert_allclose(rec_i.H, 60 / 0.85, atol=1e-3)
    assert rep_i["gaps_in_record"] == 1 and rep_i["segments"] == 2
    t_abs = rec_i.t + rec_i.metadata["t_offset_s"]
    assert not np.any((t_abs > 201.0) & (t_abs < 229.0))  # the gap stays a gap
    assert "agreement_with_recorder_hr_bpm" in rep_i


def test_empatica_files_alone_and_corrupt(tmp_path):
    folder = write_empatica(tmp_path / "E4")
    (raw,) = read_sources(folder / "IBI.csv")
    assert raw.fmt == "empatica-ibi" and raw.start_unix_s == START
    (raw,) = read_sources(folder / "HR.csv")
    assert raw.fmt == "empatica-hr"
    bad = tmp_path / "E5"
    bad.mkdir()
    (bad / "IBI.csv").write_text(f"{START}, IBI\n1.0,0.8\n2.0,x\n")
    with pytest.raises(RecordingError, match="row 3"):
        read_sources(bad, empatica_source="ibi")


def test_rr_text_exports(tmp_path):
    rr_ms = 800 + 20 * np.sin(np.arange(200) / 5)
    elite = tmp_path / "elite.txt"  # Elite HRV / Polar Flow: one interval [ms] per line
    elite.write_text("\n".join(f"{v:.0f}" for v in rr_ms) + "\n")
    polar = tmp_path / "polar_RR.txt"  # Polar Sensor Logger: semicolon table
    polar.write_text("Phone timestamp;RR-interval [ms]\n" + "\n".join(
        f"2024-05-01T10:00:{k % 60:02d}.000;{v:.0f}" for k, v in enumerate(rr_ms)) + "\n")
    kubios = tmp_path / "kubios.txt"  # two columns: time [s], RR [s]
    kubios.write_text("\n".join(f"{t:.3f}\t{v / 1000:.3f}" for t, v in
                                zip(np.cumsum(rr_ms) / 1000, rr_ms, strict=True)) + "\n")
    logger = tmp_path / "hrvlogger.csv"  # HRV Logger: date, timestamp, rr, since start
    logger.write_text("date, timestamp, rr, since start\n" + "\n".join(
        f"2024-05-01 10:00:00 +0000, {int(s)}, {v:.0f}, {int(s)}" for s, v in
        zip(np.cumsum(rr_ms), rr_ms, strict=True)) + "\n")
    for f in (elite, polar, kubios, logger):
        (raw,) = read_sources(f)
        rec, rep = ingest(raw)
        assert rep["accepted_intervals"] >= 195, f.name
        assert 72 < rec.H.mean() < 78, f.name
    bad = tmp_path / "garbage.txt"
    bad.write_text("12\nhello world\n13\n")
    with pytest.raises(RecordingError, match="garbage.txt"):
        read_sources(bad)


def test_rr_list_with_a_missing_interval_is_a_gap_not_a_bridge(tmp_path):
    f = tmp_path / "rr.csv"
    f.write_text("rr_ms,quality\n" + "\n".join(["800,ok"] * 50 + [",artefact"]
                                                + ["800,ok"] * 50) + "\n")
    (raw,) = read_sources(f)
    _, rep = ingest(raw)
    assert rep["gaps_in_record"] == 1 and rep["accepted_intervals"] == 100


def test_column_mapping_through_the_cli(tmp_path, capsys):
    f = tmp_path / "mine.csv"
    t = 0.9 * np.arange(1, 300)
    f.write_text("time,RR_ms,note\n" + "\n".join(f"{x:.3f},900,ok" for x in t) + "\n")
    out = tmp_path / "out"
    assert main(["ingest", str(f), "--out", str(out), "--no-progress",
                 "--columns", "t=time,rr=RR_ms"]) == 0
    rec = read_recording_csv(out / "mine.csv")
    np.testing.assert_allclose(rec.H, 60 / 0.9, atol=1e-6)
    assert main(["ingest", str(f), "--out", str(out), "--no-progress",
                 "--columns", "t=time,rr=nope"]) == 1
    assert "no column 'nope'" in capsys.readouterr().out
    assert main(["ingest", str(f), "--out", str(out), "--columns", "x=1"]) == 1
    assert len(capsys.readouterr().err.strip().splitlines()) == 1


def _write_edf(path, beats, fs=256, duration=120, annotations=()):
    pyedflib = pytest.importorskip("pyedflib")
    ecg = synthetic_ecg(beats, fs, duration)
    hr = np.full(duration, 60 / 0.8)
    w = pyedflib.EdfWriter(str(path), 2, file_type=pyedflib.FILETYPE_EDFPLUS)
    w.setSignalHeaders([
        {"label": "ECG II", "dimension": "mV", "sample_frequency": fs, "physical_max": 5.0,
         "physical_min": -5.0, "digital_max": 32767, "digital_min": -32768},
        {"label": "HR", "dimension": "bpm", "sample_frequency": 1, "physical_max": 250.0,
         "physical_min": 0.0, "digital_max": 32767, "digital_min": -32768}])
    for onset, text in annotations:
        w.writeAnnotation(onset, -1, text)
    w.writeSamples([ecg, hr])
    w.close()


def test_edf_with_ecg_channel(tmp_path):
    f = tmp_path / "rec.edf"
    _write_edf(f, np.arange(0.5, 119.5, 0.8), annotations=[(30.0, "tilt up")])
    (raw,) = read_sources(f)
    rec, rep = ingest(raw)
    assert rep["agreement_with_recorder_hr_bpm"]["median_abs_diff"] < 1.0
    np.testing.assert_allclose(np.median(rec.H), 75.0, atol=0.5)
    assert any(lab == "tilt up" for _, lab in rec.metadata["events"])
    assert "start_local" in raw.metadata


def test_edf_corrupt_and_missing_reader(tmp_path, monkeypatch):
    f = tmp_path / "rec.edf"
    _write_edf(f, np.arange(0.5, 119.5, 0.8))
    data = bytearray(f.read_bytes())
    data[0:40] = b"\xff" * 40  # header version and patient field destroyed
    bad = tmp_path / "bad.edf"
    bad.write_bytes(bytes(data))
    with pytest.raises(RecordingError, match="bad.edf"):
        read_sources(bad)
    monkeypatch.setitem(sys.modules, "pyedflib", None)
    with pytest.raises(RecordingError, match="pip install"):
        read_sources(f)


def test_random_noise_ecg_is_refused():
    rng = np.random.default_rng(3)
    raw = RawSource("noise", "noise.edf", "edf", ecg=rng.standard_normal(120 * 500), fs_ecg=500.0)
    with pytest.raises(RecordingError, match="irregularity|beat rule"):
        ingest(raw)
    beats = np.arange(0.5, 119.5, 0.8)
    ok = RawSource("ecg", "ecg.edf", "edf", ecg=synthetic_ecg(beats, 500, 120), fs_ecg=500.0)
    _, rep = ingest(ok)
    assert rep["rr_irregularity"] < MAX_RR_IRREGULARITY


def test_disagreement_with_the_recorder_channel_is_refused():
    beats = np.arange(0.5, 119.5, 0.8)
    hr_channel = (np.arange(120.0), np.full(120, 75.0 + 20.0))
    raw = RawSource("x", "x.mat", "labchart", ecg=synthetic_ecg(beats, 500, 120), fs_ecg=500.0,
                    hr_channel=hr_channel)
    with pytest.raises(RecordingError, match="recorder's own channel"):
        ingest(raw)


def test_duration_limit(tmp_path):
    f = tmp_path / "long.csv"
    f.write_text("beat_time\n" + "\n".join(f"{k * 1.0:.1f}" for k in range(20)) + "\n2e6\n")
    with pytest.raises(RecordingError, match="48 h"):
        ingest(read_sources(f)[0])


def _wfdb_record(tmp_path):
    import wfdb

    fs, n = 250, 300
    beats = np.round(0.8 * np.arange(1, n) * fs).astype(int)
    (tmp_path / "rec.hea").write_text(f"rec 1 {fs} {n * fs}\nrec.dat 16 200 16 0 0 0 0 ECG\n")
    wfdb.wrann("rec", "wqrs", beats, symbol=["N"] * beats.size, fs=fs, write_dir=str(tmp_path))
    wfdb.wrann("rec", "anI", np.array([30 * fs, 90 * fs]), symbol=['"', '"'],
               aux_note=["Start tilt", "Stand up"], fs=fs, write_dir=str(tmp_path))
    return tmp_path / "rec.hea"


def test_wfdb_events_to_events_csv(tmp_path):
    hea = _wfdb_record(tmp_path)
    out = tmp_path / "out"
    assert main(["ingest", str(hea), "--out", str(out), "--no-progress"]) == 0
    events = read_events_csv(out / "posture_rec.events.csv")
    rep = json.loads((out / "posture_rec.ingest.json").read_text())
    off = rep["time"]["t_offset_s"]
    assert [lab for _, lab in events] == ["Start tilt", "Stand up"]
    assert events[0][0] == pytest.approx(30.0 - off, abs=1e-3)


@pytest.mark.parametrize("seed", range(6))
def test_corrupt_wfdb_annotation_is_refused(tmp_path, capsys, seed):
    """200 flipped bytes (seed 0 makes a "## time..." note that hangs wfdb.rdann itself)."""
    hea = _wfdb_record(tmp_path)
    ann = tmp_path / ("rec.wqrs" if seed % 3 else "rec.anI")
    data = bytearray(ann.read_bytes())
    rng = np.random.default_rng(seed)
    for k in rng.choice(np.arange(len(data)), min(200, len(data) // 3), replace=False):
        data[k] = rng.integers(0, 256)
    ann.write_bytes(bytes(data))
    out = tmp_path / "out"
    code = main(["ingest", str(hea), "--out", str(out), "--no-progress"])
    text = capsys.readouterr().out
    if code == 0:  # damage the reader cannot see must still give a sane recording
        rep = json.loads((out / "posture_rec.ingest.json").read_text())
        assert rep["duration_s"] < 300
    else:
        assert not (out / "posture_rec.csv").exists()
        assert "rec.wqrs" in text or "rec.anI" in text or "rec.hea" in text


def test_stress_predict_time_log_gives_phase_events(tmp_path):
    """A Time_logs.xlsx laid out as the data set's (phase names on row 1, Start/End on row 2,
    day fractions, Excel serial date); the second phase is logged on a 12-hour clock."""
    openpyxl = pytest.importorskip("openpyxl")
    wb = openpyxl.Workbook()
    ws = wb.active
    ws["A1"], ws["E1"], ws["G1"], ws["I1"], ws["K1"] = ("S. ID.", "Consent", "Stroop Test",
                                                        "Relax", "Date")
    for col in "EGI":
        ws[f"{col}2"] = "Start"
        ws[f"{chr(ord(col) + 1)}2"] = "End"
    # 2022-02-07 (serial 44599), Irish time = UTC in February; 11:55-12:00, 12:00-12:05 as
    # 00:00-00:05 (12-hour clock), 12:05-12:10
    ws.append(["S01", None, None, None, 11 * 3600 / 86400 + 55 / 1440, 12 / 24,
               0.0, 5 / 1440, 12 / 24 + 5 / 1440, 12 / 24 + 10 / 1440, 44599])
    wb.save(tmp_path / "Time_logs.xlsx")
    folder = write_empatica(tmp_path / "S01")
    noon = 1644235200.0  # 2022-02-07 12:00 UTC
    (folder / "tags.csv").write_text(f"{noon + 20:.0f}\n{noon + 300:.0f}\n")
    from baroinv.baroreflex.data.readers.stress_predict import time_log_events

    events, note = time_log_events(folder)
    got = dict((label, t) for t, label in events)
    assert got["Stroop Test start"] == noon + 20  # moved to the button press 20 s later
    assert got["Stroop Test end"] == noon + 300 and got["Relax start"] == noon + 300
    assert got["Consent start"] == noon - 300
    assert "12-hour clock" in note
    (raw,) = read_sources(folder)
    assert any(lab == "Stroop Test start" for _, lab in raw.events)
