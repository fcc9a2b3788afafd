"""From raw signals to beat series and to the uniform heart-rate / pressure grid.

    R peaks       wfdb.processing.gqrs_detect on the ECG scaled to a unit R-wave amplitude
                  (99.9th percentile of |ECG|), refined to the local ECG maximum
                  (wfdb.processing.correct_peaks, 60 ms search radius). GQRS, not XQRS:
                  on a Valsalva record XQRS found 53 of ~120 beats, GQRS all of them.
    beat rule     an RR interval is rejected when it is outside 0.3-2.0 s (30-200 bpm) or
                  differs by more than 20 % from the median of the 11 intervals around it
                  (ectopic beats, missed or extra detections)
    heart rate    60 / RR at the time of the beat ending each accepted interval, linearly
                  interpolated onto a uniform grid (5 Hz by default, as in the paper)
    MAP           beat-to-beat mean arterial pressure: the integral of the pressure wave over
                  each accepted RR interval divided by its length, at the interval's midpoint;
                  beats whose mean is outside 30-200 mmHg are rejected (artefacts, cuff
                  recalibration); then interpolated onto the same grid

Every step returns what it dropped, for the ingest report.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

RR_RANGE_S = (0.3, 2.0)
RR_MEDIAN_TOLERANCE = 0.20
RR_MEDIAN_WINDOW = 11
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


def clean_beats(beat_times: np.ndarray) -> BeatSeries:
    """Apply the beat rule to beat times [s]."""
    t = np.asarray(beat_times, dtype=float)
    rr = np.diff(t)
    in_range = (rr >= RR_RANGE_S[0]) & (rr <= RR_RANGE_S[1])
    med = _running_median(rr, RR_MEDIAN_WINDOW)
    near_median = np.abs(rr - med) <= RR_MEDIAN_TOLERANCE * med
    accepted = in_range & near_median
    report = {"beats": int(t.size), "intervals": int(rr.size),
              "rejected_out_of_range": int((~in_range).sum()),
              "rejected_ectopic_or_missed": int((in_range & ~near_median).sum()),
              "accepted_intervals": int(accepted.sum())}
    return BeatSeries(t, accepted, report)


def _running_median(x, window):
    from scipy.ndimage import median_filter

    return median_filter(x, size=window, mode="nearest") if x.size else x


def uniform_grid(t0: float, t1: float, fs: float) -> np.ndarray:
    n = int(np.floor((t1 - t0) * fs + 1e-9)) + 1
    return t0 + np.arange(n) / fs


def heart_rate_on_grid(beats: BeatSeries, grid: np.ndarray) -> np.ndarray:
    """60/RR of accepted intervals at their end beat, linearly interpolated [bpm]."""
    t_end = beats.beat_times[1:][beats.accepted]
    hr = 60.0 / beats.rr[beats.accepted]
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
