"""From raw signals to beat series and to the uniform heart-rate / pressure grid.

    R peaks       wfdb.processing.gqrs_detect on the ECG scaled to a unit R-wave amplitude
                  (99.9th percentile of |ECG|), refined to the local ECG maximum
                  (wfdb.processing.correct_peaks, 60 ms search radius). GQRS, not XQRS:
                  on a Valsalva record XQRS found 53 of ~120 beats, GQRS all of them.
    beat rule     an RR interval is rejected when it is outside 0.3-2.0 s (30-200 bpm) or
                  differs by more than 20 % from the median of the 11 intervals around it
                  (ectopic beats, missed or extra detections). Kept over the
                  Lipponen-Tarvainen (2019) correction (neurokit2's signal_fixpeaks) because
                  it agrees better with the recorders' own heart rate on the shared ECG
                  recordings: median |dH| 0.371 vs 0.382 bpm pooled, better on 10 of 12
                  (comparisons/bench/beats.py)
    heart rate    60 / RR at the time of the beat ending each accepted interval (the
                  alignment convention: an interval's rate belongs to its closing beat),
                  linearly interpolated onto a uniform grid (5 Hz by default, as in the
                  paper) *only inside* stretches where accepted beats are at most
                  ``MAX_BRIDGED_GAP_S`` apart; grid points in longer stretches (missing
                  beats, a gap in the recorder's own series) are left out, so the gap stays
                  a gap in t and is never bridged by interpolation
    gaps          interval-based sources (Empatica IBI.csv, RR lists with time stamps) mark
                  an interval whose start does not meet the previous one's end as a gap in
                  the record, not as an RR interval: it is never accepted
    regularity    median |RR_k - RR_k-1| / median RR over successive measured in-range
                  intervals: sinus rhythm (even with respiratory arrhythmia) stays well below
                  0.1, R peaks "found" in noise give about 0.3 or more
    MAP           beat-to-beat mean arterial pressure: the integral of the pressure wave over
                  each accepted RR interval divided by its length, at the interval's midpoint;
                  beats whose mean is outside 30-200 mmHg are rejected (artefacts, cuff
                  recalibration); then interpolated onto the same grid

Every step returns what it dropped, for the ingest report.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from baroinv.baroreflex.model.units import rr_to_bpm

RR_RANGE_S = (0.3, 2.0)
RR_MEDIAN_TOLERANCE = 0.20
RR_MEDIAN_WINDOW = 11
#: Longest stretch [s] between accepted beats (or heart-rate samples) that is interpolated.
MAX_BRIDGED_GAP_S = 5.0
#: Two interval time stamps closer than this [s] are the same beat (E4 stamps are 1/64 s).
BEAT_MATCH_TOLERANCE_S = 0.05
MAP_RANGE = (30.0, 200.0)


@dataclass
class BeatSeries:
    """Beat times [s] and per-interval acceptance; ``report`` says what was dropped."""

    beat_times: np.ndarray
    accepted: np.ndarray  # per RR interval (len = beats - 1)
    report: dict = field(default_factory=dict)

    @property
    def rr(self) -> np.ndarray:
        return np.diff(self.beat_times)


def detect_r_peaks(ecg: np.ndarray, fs: float) -> np.ndarray:
    """Sample indices of R peaks (GQRS + refinement to the local maximum of |ECG|)."""
    from wfdb import processing

    x = np.asarray(ecg, dtype=float)
    x = x - np.median(x)
    if np.abs(np.percentile(x, 0.1)) > np.abs(np.percentile(x, 99.9)):  # inverted lead
        x = -x
    # GQRS thresholds assume millivolts; recorders store V (LabChart) or normalised units
    x = x / max(np.percentile(np.abs(x), 99.9), 1e-12)
    peaks = processing.gqrs_detect(sig=x, fs=fs)
    if peaks.size == 0:
        return peaks
    radius = max(1, int(0.06 * fs))
    refined = processing.correct_peaks(x, peaks, search_radius=radius, smooth_window_size=
                                       max(3, int(0.02 * fs)), peak_dir="up")
    return np.unique(refined[(refined >= 0) & (refined < x.size)])


def clean_beats(beat_times: np.ndarray, measured: np.ndarray | None = None) -> BeatSeries:
    """Apply the beat rule to beat times [s].

    ``measured`` (per interval, default all True) is False where consecutive beat times
    enclose a gap in the record rather than one RR interval (see :func:`beats_from_intervals`).
    """
    t = np.asarray(beat_times, dtype=float)
    rr = np.diff(t)
    measured = np.ones(rr.size, bool) if measured is None else np.asarray(measured, bool)
    in_range = measured & (rr >= RR_RANGE_S[0]) & (rr <= RR_RANGE_S[1])
    med = np.full(rr.size, np.nan)
    med[measured] = _running_median(rr[measured], RR_MEDIAN_WINDOW)
    near_median = np.abs(rr - med) <= RR_MEDIAN_TOLERANCE * med
    accepted = in_range & near_median
    report = {"beats": int(t.size), "intervals": int(measured.sum()),
              "gaps_in_record": int((~measured).sum()),
              "rejected_out_of_range": int((measured & ~in_range).sum()),
              "rejected_ectopic_or_missed": int((in_range & ~near_median).sum()),
              "accepted_intervals": int(accepted.sum()),
              "rr_irregularity": rr_irregularity(rr, in_range)}
    return BeatSeries(t, accepted, report)


def rr_irregularity(rr: np.ndarray, usable: np.ndarray) -> float:
    """median |RR_k - RR_(k-1)| / median RR over pairs of successive usable intervals
    (dimensionless; NaN with fewer than 3 pairs)."""
    pair = usable[1:] & usable[:-1]
    if pair.sum() < 3:
        return float("nan")
    return float(np.median(np.abs(np.diff(rr))[pair]) / np.median(rr[usable]))


def beats_from_intervals(t_end: np.ndarray, rr: np.ndarray,
                         tolerance_s: float = BEAT_MATCH_TOLERANCE_S):
    """Beat times [s] and the per-interval ``measured`` mask from intervals given as
    (time of the closing beat [s], length [s]). An interval whose start does not meet the
    previous interval's end within ``tolerance_s`` opens a new run: the stretch in between
    is a gap (measured = False), never an RR interval."""
    t_end, rr = np.asarray(t_end, float), np.asarray(rr, float)
    beats, measured = [], []
    for k in range(t_end.size):
        start = t_end[k] - rr[k]
        if not beats or abs(start - beats[-1]) > tolerance_s:
            if beats:
                if start <= beats[-1]:  # overlapping stamps: keep order, drop the overlap
                    continue
                measured.append(False)
            beats.append(start)
        measured.append(True)
        beats.append(t_end[k])
    return np.asarray(beats), np.asarray(measured, bool)


def _running_median(x, window):
    from scipy.ndimage import median_filter

    return median_filter(x, size=window, mode="nearest") if x.size else x


def uniform_grid(t0: float, t1: float, fs: float) -> np.ndarray:
    n = int(np.floor((t1 - t0) * fs + 1e-9)) + 1
    return t0 + np.arange(n) / fs


def bridged(grid: np.ndarray, t_known: np.ndarray,
            max_gap_s: float = MAX_BRIDGED_GAP_S) -> np.ndarray:
    """Mask of grid points that lie within ``t_known``'s span and between two known times at
    most ``max_gap_s`` apart (or on a known time): the points interpolation may fill."""
    t_known = np.asarray(t_known, float)
    k = np.searchsorted(t_known, grid, side="right")
    inside = (k > 0) & (k < t_known.size)
    on_last = np.isclose(grid, t_known[-1]) if t_known.size else np.zeros(grid.size, bool)
    kk = np.clip(k, 1, max(t_known.size - 1, 1))
    span = t_known[kk] - t_known[kk - 1] if t_known.size > 1 else np.full(grid.size, np.inf)
    return (inside & (span <= max_gap_s)) | on_last


def longest_gap_s(t_known: np.ndarray) -> float:
    """Longest stretch [s] between consecutive known times (0 for fewer than 2)."""
    return float(np.max(np.diff(t_known))) if np.size(t_known) > 1 else 0.0


def heart_rate_on_grid(beats: BeatSeries, grid: np.ndarray) -> np.ndarray:
    """60/RR of accepted intervals at their end beat, linearly interpolated [bpm]."""
    t_end = beats.beat_times[1:][beats.accepted]
    hr = rr_to_bpm(beats.rr[beats.accepted])
    if hr.size < 2:
        raise ValueError("fewer than two accepted beats")
    return np.interp(grid, t_end, hr)


def beat_mean_pressure(t_sig: np.ndarray, bp: np.ndarray, beats: BeatSeries):
    """(midpoint times [s], MAP [mmHg], report) over accepted RR intervals."""
    cum = np.concatenate([[0.0], np.cumsum(0.5 * (bp[1:] + bp[:-1]) * np.diff(t_sig))])
    a, b = beats.beat_times[:-1], beats.beat_times[1:]
    integral = np.interp(b, t_sig, cum) - np.interp(a, t_sig, cum)
    mean = integral / (b - a)
    inside = (a >= t_sig[0]) & (b <= t_sig[-1])
    plausible = (mean >= MAP_RANGE[0]) & (mean <= MAP_RANGE[1])
    keep = beats.accepted & inside & plausible
    report = {"map_beats": int(keep.sum()),
              "map_rejected_implausible": int((beats.accepted & inside & ~plausible).sum())}
    return 0.5 * (a + b)[keep], mean[keep], report
