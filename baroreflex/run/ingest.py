"""Real recordings -> the project's recordings (t [s], H [bpm], P = MAP [mmHg] if known).

Sanity limits (a source failing one is refused with one line naming the file and the limit):

    duration              at most ``MAX_DURATION_S`` (48 h): longer means a corrupt time base
    accepted beats        at least ``MIN_ACCEPTED_FRACTION`` (50 %) of the measured RR
                          intervals pass the beat rule (``baroinv.baroreflex.data.extract``)
    rhythm                RR irregularity (median |dRR| / median RR) at most
                          ``MAX_RR_IRREGULARITY``: R peaks found in noise are irregular,
                          sinus rhythm is not
    recorder agreement    where the source carries its own heart-rate channel, the median
                          |H - H_recorder| is at most ``MAX_RECORDER_DISAGREEMENT_BPM``

Gaps: H is interpolated onto the uniform grid only between accepted beats (or heart-rate
samples) at most ``MAX_BRIDGED_GAP_S`` apart; grid points in longer stretches are left out, so
t keeps the gap. Time: the recording's t = 0 is the first grid point; ``t_offset_s`` is that
point on the source's clock and ``start_unix_s`` (when the format records it) that clock's
zero, so a sample's absolute time is ``start_unix_s + t_offset_s + t``. Events are moved to
the recording's t the same way.
"""

from __future__ import annotations

import datetime as _dt

import numpy as np
from baroinv.baroreflex.data.extract import (
    MAX_BRIDGED_GAP_S,
    beat_mean_pressure,
    bridged,
    clean_beats,
    detect_r_peaks,
    heart_rate_on_grid,
    longest_gap_s,
    uniform_grid,
)
from baroinv.baroreflex.data.readers import RawSource
from baroinv.baroreflex.data.recording import Recording, RecordingError
from baroinv.baroreflex.model.units import rr_to_bpm

MAX_DURATION_S = 48 * 3600.0
MIN_ACCEPTED_FRACTION = 0.5
MAX_RR_IRREGULARITY = 0.15
MAX_RECORDER_DISAGREEMENT_BPM = 5.0
HR_SERIES_RANGE_BPM = (20.0, 250.0)


def ingest(raw: RawSource, fs: float = 5.0, max_gap_s: float = MAX_BRIDGED_GAP_S
           ) -> tuple[Recording, dict]:
    """Heart rate (and MAP) of ``raw`` on a uniform ``fs`` grid, with a report of drops.

    The recording's ``metadata["events"]`` holds the protocol events as [t, label] on the
    recording's own time axis."""
    if not (np.isfinite(fs) and fs > 0):
        raise RecordingError(raw.source, f"output rate {fs!r} Hz must be a positive number")
    report = {"name": raw.name, "source": raw.source, "format": raw.fmt, "fs_hz": fs}
    beats = None
    if raw.ecg is not None:
        _check_duration(raw, raw.ecg.size / raw.fs_ecg)
        peaks = detect_r_peaks(raw.ecg, raw.fs_ecg)
        report["r_peaks"] = int(peaks.size)
        beats = clean_beats(peaks / raw.fs_ecg)
    elif raw.beat_times is not None:
        bt = np.asarray(raw.beat_times, float)
        if bt.size >= 2:
            _check_duration(raw, bt[-1] - bt[0])
        beats = clean_beats(bt, raw.beat_measured)
    if beats is not None:
        report.update(beats.report)
        _check_beats(raw, beats.report)
        ok_end = beats.beat_times[1:][beats.accepted]
        grid = uniform_grid(np.ceil(ok_end[0] * fs) / fs, ok_end[-1], fs)
        grid = grid[bridged(grid, ok_end, max_gap_s)]
        report["longest_gap_s"] = longest_gap_s(ok_end)
        H = heart_rate_on_grid(beats, grid)
        if raw.reference_beats is not None:
            ref = clean_beats(raw.reference_beats, raw.reference_measured)
            report["agreement_with_reference_beats_bpm"] = _agreement(
                grid, H, ref.beat_times[1:][ref.accepted], rr_to_bpm(ref.rr[ref.accepted]),
                max_gap_s)
    elif raw.hr_series is not None:
        t_hr, hr = (np.asarray(x, float) for x in raw.hr_series)
        lo, hi = HR_SERIES_RANGE_BPM
        ok = np.isfinite(hr) & (hr > lo) & (hr < hi)
        report["hr_samples"] = int(hr.size)
        report["hr_rejected_implausible"] = int((~ok).sum())
        if ok.sum() < 3:
            raise RecordingError(raw.source, "fewer than three plausible heart-rate samples")
        t_ok = t_hr[ok]
        _check_duration(raw, t_ok[-1] - t_ok[0])
        gap = max(max_gap_s, 1.5 * float(np.median(np.diff(t_ok))))
        grid = uniform_grid(t_ok[0], t_ok[-1], fs)
        grid = grid[bridged(grid, t_ok, gap)]
        report["longest_gap_s"] = longest_gap_s(t_ok)
        H = np.interp(grid, t_ok, hr[ok])
        if raw.reference_beats is not None:
            ref = clean_beats(raw.reference_beats, raw.reference_measured)
            report["agreement_with_reference_beats_bpm"] = _agreement(
                grid, H, ref.beat_times[1:][ref.accepted], rr_to_bpm(ref.rr[ref.accepted]),
                max_gap_s)
    else:
        raise RecordingError(raw.source, "no ECG, beats or heart rate in this source")
    if grid.size < 2:
        raise RecordingError(raw.source, "no stretch of accepted beats to put on a grid")

    if raw.hr_channel is not None:
        t_c, hr_c = raw.hr_channel
        ok = np.isfinite(hr_c) & (hr_c > HR_SERIES_RANGE_BPM[0]) & (hr_c < HR_SERIES_RANGE_BPM[1])
        if ok.sum() >= 2:
            agree = _agreement(grid, H, t_c[ok], hr_c[ok], max_gap_s)
            report["agreement_with_recorder_hr_bpm"] = agree
            if agree["median_abs_diff"] > MAX_RECORDER_DISAGREEMENT_BPM:
                raise RecordingError(raw.source, f"heart rate differs from the recorder's own "
                                     f"channel by {agree['median_abs_diff']:.1f} bpm (median; "
                                     f"limit {MAX_RECORDER_DISAGREEMENT_BPM:g}): beats not "
                                     "trustworthy")

    P = None
    if raw.bp is not None and beats is not None:
        t_bp = np.arange(raw.bp.size) / raw.fs_bp
        t_mid, mean_p, rep = beat_mean_pressure(t_bp, raw.bp, beats)
        report.update(rep)
        if t_mid.size >= 3:
            P = np.interp(grid, t_mid, mean_p)
            report["map_longest_gap_s"] = longest_gap_s(t_mid)
    t = grid - grid[0]
    segments = int(1 + np.sum(np.diff(grid) > 1.5 / fs))
    report.update({"samples": int(t.size), "duration_s": float(t[-1]),
                   "segments": segments,
                   "H_range_bpm": [float(H.min()), float(H.max())],
                   "H_p1_p99_bpm": [float(np.percentile(H, 1)), float(np.percentile(H, 99))]})
    if P is not None:
        report["P_range_mmHg"] = [float(P.min()), float(P.max())]
    time = time_block(raw, float(grid[0]))
    report["time"] = time
    events = [[round(float(te) - float(grid[0]), 3), str(label)] for te, label in raw.events]
    report["events"] = len(events)
    report["source_metadata"] = raw.metadata
    meta = {"source": raw.source, "format": raw.fmt, **raw.metadata, **time,
            "events": events}
    return Recording(t, H, P, None, raw.name, meta), report


def time_block(raw: RawSource, t_offset_s: float) -> dict:
    """The absolute-time facts of a recording (documented in the module docstring)."""
    out = {"t_offset_s": t_offset_s,
           "time_convention": "absolute time = start_unix_s + t_offset_s + t; heart rate of "
                              "an RR interval is placed at its closing beat"}
    if raw.start_unix_s is not None:
        first = raw.start_unix_s + t_offset_s
        out["start_unix_s"] = float(raw.start_unix_s)
        out["first_sample_utc"] = _dt.datetime.fromtimestamp(first, _dt.UTC).isoformat()
    return out


def _check_duration(raw: RawSource, seconds: float):
    if not np.isfinite(seconds) or seconds > MAX_DURATION_S:
        raise RecordingError(raw.source, f"spans {seconds / 3600:.1f} h, more than the "
                             f"{MAX_DURATION_S / 3600:g} h limit: the time base looks corrupt")


def _check_beats(raw: RawSource, rep: dict):
    if rep["accepted_intervals"] < 3:
        raise RecordingError(raw.source, "fewer than three accepted beats")
    frac = rep["accepted_intervals"] / max(rep["intervals"], 1)
    if frac < MIN_ACCEPTED_FRACTION:
        raise RecordingError(raw.source, f"only {100 * frac:.0f} % of the RR intervals pass "
                             f"the beat rule (at least {100 * MIN_ACCEPTED_FRACTION:.0f} % "
                             "needed): not a usable beat series")
    irr = rep["rr_irregularity"]
    if np.isfinite(irr) and irr > MAX_RR_IRREGULARITY:
        raise RecordingError(raw.source, f"RR irregularity {irr:.2f} exceeds "
                             f"{MAX_RR_IRREGULARITY:g} (median |dRR| / median RR): the beats "
                             "look like noise, not a heart rhythm")


def _agreement(grid, H, t_ref, hr_ref, max_gap_s: float = MAX_BRIDGED_GAP_S) -> dict:
    inside = bridged(grid, t_ref, max_gap_s)
    if not inside.any():
        return {"median_abs_diff": float("nan"), "p95_abs_diff": float("nan"), "samples": 0}
    d = np.abs(H[inside] - np.interp(grid[inside], t_ref, hr_ref))
    return {"median_abs_diff": float(np.median(d)), "p95_abs_diff": float(np.percentile(d, 95)),
            "samples": int(inside.sum())}


def write_ingested(raw: RawSource, outdir, fs: float = 5.0) -> dict:
    """Ingest ``raw`` and write ``<name>.csv``, ``<name>.ingest.json`` and (when the source
    has events) ``<name>.events.csv`` into ``outdir``, each atomically; returns the report."""
    import json
    from pathlib import Path

    from baroinv.baroreflex.data.atomic import write_text_atomic
    from baroinv.baroreflex.data.events import write_events_csv
    from baroinv.baroreflex.data.recording import write_recording_csv

    rec, report = ingest(raw, fs)
    outdir = Path(outdir)
    write_recording_csv(rec, outdir / f"{rec.name}.csv")
    write_text_atomic(outdir / f"{rec.name}.ingest.json", json.dumps(report, indent=2) + "\n")
    if rec.metadata["events"]:
        write_events_csv(rec.metadata["events"], outdir / f"{rec.name}.events.csv")
    return report


def ingest_file(source: str, outdir: str, fs: float, columns: dict | None = None,
                empatica_source: str = "hr"):
    """Ingest every recording of ``source`` into ``outdir`` (``baroinv ingest``); a picklable
    batch task returning a TaskResult whose ``info["reports"]`` holds the extraction reports."""
    from pathlib import Path

    from baroinv.baroreflex.data.readers import read_sources
    from baroinv.baroreflex.run.batch import TaskResult

    done = [write_ingested(raw, Path(outdir), fs)
            for raw in read_sources(source, columns, empatica_source)]
    return TaskResult(Path(source).name, "done", "", {"reports": done})


def report_table(reports: list[dict]) -> str:
    """One line per ingested recording: format, samples, heart-rate range, pressure range,
    beats dropped and agreement with the recorder's own heart rate."""
    lines = [f"{'recording':22} {'format':16} {'samples':>7} {'H p1-p99 bpm':>13} "
             f"{'MAP range mmHg':>15} {'beats dropped':>13} {'vs recorder HR':>15}"]
    for r in reports:
        dropped = (r.get("rejected_out_of_range", 0) + r.get("rejected_ectopic_or_missed", 0)
                   + r.get("hr_rejected_implausible", 0))
        agree = r.get("agreement_with_recorder_hr_bpm") or r.get(
            "agreement_with_reference_beats_bpm")
        p = r.get("P_range_mmHg")
        p_text = f"{p[0]:.0f}-{p[1]:.0f}" if p else "-"
        agree_text = f"{agree['median_abs_diff']:.2f} bpm" if agree else "-"
        lo, hi = r["H_p1_p99_bpm"]
        lines.append(f"{r['name']:22} {r['format']:16} {r['samples']:7d} {lo:6.1f}-{hi:<6.1f} "
                     f"{p_text:>15} {dropped:13d} {agree_text:>15}")
    return "\n".join(lines)
