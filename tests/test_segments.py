"""Gaps in t: segments estimated separately, never interpolated over, never scored."""

import json

import numpy as np
import pytest
from baroinv.baroreflex.data.recording import (
    Recording,
    RecordingError,
    gap_limit,
    write_recording_csv,
)
from baroinv.baroreflex.data.synthetic import SyntheticConfig, generate
from baroinv.baroreflex.estimators import registry as methods
from baroinv.baroreflex.estimators.metrics import scored_mask
from baroinv.baroreflex.estimators.result import FLAG_GAP
from baroinv.baroreflex.run.segments import estimate_in_segments, split_at_gaps

from baroinv.cli import main


@pytest.fixture(scope="module")
def holed():
    """A 900 s simulated recording at 5 Hz with a 600 s hole between 150 s and 750 s."""
    rec = next(iter(generate(1, seed=3, config=SyntheticConfig(duration_s=900, fs_hz=5,
                                                               noise_bpm=0.5))))
    keep = (rec.t < 150) | (rec.t >= 750)
    return Recording(rec.t[keep], rec.H[keep], rec.P[keep], rec.Psp[keep], "holed")


def test_gap_limit_is_five_seconds_or_five_median_steps():
    assert gap_limit(np.arange(100) * 0.2) == 5.0
    assert gap_limit(np.arange(100) * 2.0) == 10.0


def test_split_at_gaps(holed):
    ranges = split_at_gaps(holed)
    assert len(ranges) == 2 and holed.t[ranges[0][1] - 1] < 150 <= 750 <= holed.t[ranges[1][0]]


@pytest.mark.parametrize("method", ["algebraic", "smo", "ocp"])
def test_every_method_estimates_segments_and_invents_nothing_in_the_gap(holed, method):
    fn, cls = methods.get(method).estimate, methods.get(method).config_class
    est = estimate_in_segments(fn, holed, config=cls())
    assert est.ok, est.message
    assert not np.any((est.t > 150) & (est.t < 750)), "samples invented inside the gap"
    gap_flagged = est.t[(est.flags & FLAG_GAP) != 0]
    assert gap_flagged.size == 2 and gap_flagged[0] < 150 and gap_flagged[1] >= 750
    assert "1 gap(s)" in est.message and len(est.extra["segments"]) == 2
    # metrics: every segment trimmed at both ends, gap samples never scored
    mask = scored_mask(est.t, flags=est.flags)
    assert not np.any(mask & ((est.flags & FLAG_GAP) != 0))
    assert not np.any(mask & (est.t >= 750) & (est.t < 770))  # second segment's transient
    assert est.metrics["Psp"]["n_scored"] == int(mask.sum())
    assert est.metrics["Psp"]["smape"] < 0.05


def test_solve_writes_no_interpolated_samples(holed, tmp_path):
    write_recording_csv(holed, tmp_path / "holed.csv")
    out = tmp_path / "out"
    assert main(["solve", str(tmp_path / "holed.csv"), "--out", str(out), "--jobs", "0",
                 "--no-progress"]) == 0
    t = np.loadtxt(out / "holed.csv", delimiter=",", skiprows=1)[:, 0]
    diag = json.loads((out / "holed.json").read_text())
    assert t.size <= len(holed) and not np.any((t > 150) & (t < 750))
    assert diag["status"] == "success_with_flags" and diag["gaps"][0]["length_s"] > 590


def test_short_segment_is_left_out_and_listed(holed):
    t = np.concatenate([holed.t, holed.t[-1] + 100 + 0.2 * np.arange(5)])
    H = np.concatenate([holed.H, np.full(5, 80.0)])
    rec = Recording(t, H, name="tail")
    fn, cls = methods.get("algebraic").estimate, methods.get("algebraic").config_class
    est = estimate_in_segments(fn, rec, config=cls())
    assert est.ok and est.t[-1] < t[-6] + 1e-9 and est.flags[-1] & FLAG_GAP
    assert [s["status"] for s in est.extra["segments"]][-1] == "not estimated"


def test_t_in_milliseconds_is_refused_suggesting_ms():
    t = np.arange(200) * 200.0  # 5 Hz written in ms
    with pytest.raises(RecordingError, match="milliseconds"):
        Recording(t, np.full(200, 70.0))


def test_t_near_1e300_is_one_line():
    with pytest.raises(RecordingError, match="t must be seconds"):
        Recording(1e300 * (1 + np.arange(20) / 10), np.full(20, 70.0))
