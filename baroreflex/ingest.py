"""Real recordings -> the project's recordings (t [s], H [bpm], P = MAP [mmHg] if known)."""

from __future__ import annotations

import numpy as np

from baroreflex.extract import (
    beat_mean_pressure,
    clean_beats,
    detect_r_peaks,
    heart_rate_on_grid,
    uniform_grid,
)
from baroreflex.readers import RawSource
from baroreflex.recording import Recording, RecordingError


def ingest(raw: RawSource, fs: float = 5.0) -> tuple[Recording, dict]:
    """Heart rate (and MAP) of ``raw`` on a uniform ``fs`` grid, with a report of drops."""
    report = {"name": raw.name, "source": raw.source, "format": raw.fmt, "fs_hz": fs}
    beats = None
    if raw.ecg is not None:
        peaks = detect_r_peaks(raw.ecg, raw.fs_ecg)
        report["r_peaks"] = int(peaks.size)
        beats = clean_beats(peaks / raw.fs_ecg)
    elif raw.beat_times is not None:
        beats = clean_beats(raw.beat_times)
    if beats is not None:
        report.update(beats.report)
        ok_end = beats.beat_times[1:][beats.accepted]
        if ok_end.size < 3:
            raise RecordingError(raw.source, "fewer than three accepted beats")
        grid = uniform_grid(np.ceil(ok_end[0] * fs) / fs, ok_end[-1], fs)
        H = heart_rate_on_grid(beats, grid)
        if raw.reference_beats is not None:
            ref = clean_beats(raw.reference_beats)
            report["agreement_with_reference_beats_bpm"] = _agreement(
                grid, H, ref.beat_times[1:][ref.accepted], 60.0 / ref.rr[ref.accepted])
    elif raw.hr_series is not None:
        t_hr, hr = raw.hr_series
        ok = np.isfinite(hr) & (hr > 20) & (hr < 250)
        report["hr_samples"] = int(hr.size)
        report["hr_rejected_implausible"] = int((~ok).sum())
        grid = uniform_grid(t_hr[ok][0], t_hr[ok][-1], fs)
        H = np.interp(grid, t_hr[ok], hr[ok])
    else:
        raise RecordingError(raw.source, "no ECG, beats or heart rate in this source")

    if raw.hr_channel is not None:
        t_c, hr_c = raw.hr_channel
        ok = np.isfinite(hr_c) & (hr_c > 20) & (hr_c < 250)
        report["agreement_with_recorder_hr_bpm"] = _agreement(grid, H, t_c[ok], hr_c[ok])

    P = None
    if raw.bp is not None and beats is not None:
        t_bp = np.arange(raw.bp.size) / raw.fs_bp
        t_mid, mean_p, rep = beat_mean_pressure(t_bp, raw.bp, beats)
        report.update(rep)
        if t_mid.size >= 3:
            P = np.interp(grid, t_mid, mean_p)
    t = grid - grid[0]
    report.update({"samples": int(t.size), "duration_s": float(t[-1]),
                   "H_range_bpm": [float(H.min()), float(H.max())],
                   "H_p1_p99_bpm": [float(np.percentile(H, 1)), float(np.percentile(H, 99))]})
    if P is not None:
        report["P_range_mmHg"] = [float(P.min()), float(P.max())]
    meta = {"source": raw.source, "format": raw.fmt, "t_offset_s": float(grid[0]),
            **raw.metadata}
    return Recording(t, H, P, None, raw.name, meta), report


def _agreement(grid, H, t_ref, hr_ref) -> dict:
    inside = (grid >= t_ref[0]) & (grid <= t_ref[-1])
    d = np.abs(H[inside] - np.interp(grid[inside], t_ref, hr_ref))
    return {"median_abs_diff": float(np.median(d)), "p95_abs_diff": float(np.percentile(d, 95)),
            "samples": int(inside.sum())}
