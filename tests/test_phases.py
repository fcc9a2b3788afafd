"""baroinv phases: phase intervals from events, per-phase medians, paired statistics."""

import csv

import numpy as np
import pytest
from baroinv.baroreflex.data.events import write_events_csv
from baroinv.baroreflex.data.recording import Recording, write_recording_csv
from baroinv.comparisons.studies.phases import paired, phase_intervals

from baroinv.cli import main


def test_phase_intervals_pair_start_and_end():
    ev = [(10.0, "Task start"), (5.0, "tag"), (0.0, "Relax 1 start"), (10.0, "Relax 1 end"),
          (40.0, "Task end"), (50.0, "Lonely end")]
    assert phase_intervals(ev) == [("Relax 1", 0.0, 10.0), ("Task", 10.0, 40.0)]


def test_paired_statistics_and_holm():
    rows = []
    for k in range(10):
        s = f"S{k}"
        rows += [{"subject": s, "phase": "Relax 1", "Psp_median": 80.0 + k},
                 {"subject": s, "phase": "Relax 2", "Psp_median": 82.0 + k},
                 {"subject": s, "phase": "Task", "Psp_median": 81.0 + k + 5.0 + 0.1 * k},
                 {"subject": s, "phase": "Null", "Psp_median": 81.0 + k + (-1) ** k * 0.1}]
    res = {r["task"]: r for r in paired(rows, ["Task", "Null"])}
    assert res["Task"]["subjects"] == 10 and res["Task"]["higher_in_task"] == 10
    assert res["Task"]["median_diff"] == pytest.approx(5.45)
    assert res["Task"]["p"] < 0.01 and res["Null"]["p"] > 0.5
    assert res["Task"]["p_holm"] == pytest.approx(2 * res["Task"]["p"])


def test_phases_command_on_simulated_subjects(tmp_path):
    """Heart rate raised during the task: P_sp (algebraic) must rise there in every subject."""
    files = []
    for k in range(6):
        t = np.arange(0.0, 600.0, 0.2)
        H = 85.0 + 0.5 * k + 8.0 * ((t > 200) & (t < 400)) * np.clip((t - 200) / 20, 0, 1)
        path = tmp_path / f"S{k}.csv"
        write_recording_csv(Recording(t, H, name=f"S{k}"), path)
        write_events_csv([(20.0, "Relax 1 start"), (190.0, "Relax 1 end"),
                          (200.0, "Task start"), (400.0, "Task end"),
                          (420.0, "Relax 2 start"), (590.0, "Relax 2 end")],
                         tmp_path / f"S{k}.events.csv")
        files.append(str(path))
    out = tmp_path / "ph"
    assert main(["phases", str(tmp_path), "--out", str(out)]) == 0
    stats = {(r["task"], r["quantity"]): r for r in csv.DictReader(open(out / "stats.csv"))}
    assert int(stats[("Task", "Psp")]["higher_in_task"]) == 6
    assert float(stats[("Task", "H")]["median_diff"]) == pytest.approx(8.0, abs=0.5)
    assert (out / "phases.png").exists() and "Task" in (out / "phases.md").read_text()
    (tmp_path / "S0.events.csv").unlink()
    assert main(["phases", *files, "--out", str(out)]) == 1
