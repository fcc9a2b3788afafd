"""Empatica E4 exports (the folder E4 Connect writes: HR.csv, IBI.csv, tags.csv, ...).

    HR.csv    row 1 start time (unix UTC s), row 2 sample rate (Hz), then HR in bpm, one value
              per row (the E4 averages it over several seconds of its PPG)
    IBI.csv   row 1 "<start time (unix UTC s)>, IBI", then one row per detected beat:
              time of the beat [s from that start], interval to the previous beat [s];
              beats rejected by the E4 leave gaps (an interval that does not start where the
              previous one ended)
    tags.csv  one unix UTC time [s] per row: the wristband's button presses (the Stress-Predict
              data name it tags_SXX.csv)

HR.csv starts later than IBI.csv (the E4 needs ~10 s of PPG for its first HR value): both are
put on one clock, the folder's, whose zero is the earliest start time of its files.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from baroinv.baroreflex.data.readers.text import non_blank_lines
from baroinv.baroreflex.data.recording import Recording, RecordingError


def _float(path, text, row, what):
    try:
        value = float(text)
    except ValueError:
        raise RecordingError(path, f"{what}: {text[:40]!r} is not a number", row) from None
    if not np.isfinite(value):
        raise RecordingError(path, f"{what} is {text.strip()} (not a finite number)", row)
    return value


def read_empatica_hr_series(path) -> tuple[float, np.ndarray, np.ndarray]:
    """``HR.csv`` -> (start [unix s], t [s from start], HR [bpm]); empty rows or NaN stay
    out of the series (gaps, never filled)."""
    path = Path(path)
    lines = non_blank_lines(path)
    if len(lines) < 3:
        raise RecordingError(path, "an Empatica HR file needs a start time, a rate and values")
    start = _float(path, lines[0].split(",")[0], 1, "start time")
    fs = _float(path, lines[1].split(",")[0], 2, "sample rate")
    if not fs > 0:
        raise RecordingError(path, f"sample rate {fs:g} Hz is not positive", 2)
    values = np.empty(len(lines) - 2)
    for i, ln in enumerate(lines[2:]):
        cell = ln.split(",")[0].strip()
        try:
            values[i] = float(cell)
        except ValueError:
            raise RecordingError(path, f"{ln[:40]!r} is not a number", i + 3) from None
    t = np.arange(values.size) / fs
    ok = np.isfinite(values)
    return start, t[ok], values[ok]


def read_empatica_hr(path, name: str | None = None) -> Recording:
    """Read an Empatica ``HR.csv`` -> Recording with t [s from start] and H [bpm]."""
    path = Path(path)
    start, t, hr = read_empatica_hr_series(path)
    fs = 1.0 / np.median(np.diff(t)) if t.size > 1 else float("nan")
    return Recording(t, hr, name=name or path.parent.name or path.stem,
                     metadata={"source": str(path), "format": "empatica-hr",
                               "start_unix_s": start, "fs_hz": float(fs)})


def read_empatica_ibi(path) -> tuple[float, np.ndarray, np.ndarray]:
    """``IBI.csv`` -> (start [unix s], time of each closing beat [s], interval [s])."""
    path = Path(path)
    lines = non_blank_lines(path)
    if len(lines) < 2:
        raise RecordingError(path, "an Empatica IBI file needs a start-time row and beats")
    head = [c.strip() for c in lines[0].split(",")]
    if len(head) != 2 or head[1].upper() != "IBI":
        raise RecordingError(path, "row 1 of an Empatica IBI file is '<start time>, IBI'", 1)
    start = _float(path, head[0], 1, "start time")
    t, ibi = np.empty(len(lines) - 1), np.empty(len(lines) - 1)
    for i, ln in enumerate(lines[1:]):
        cells = ln.split(",")
        if len(cells) != 2:
            raise RecordingError(path, f"expected 'time, interval', got {ln[:40]!r}", i + 2)
        t[i] = _float(path, cells[0], i + 2, "time")
        ibi[i] = _float(path, cells[1], i + 2, "interval")
    if np.any(np.diff(t) <= 0):
        k = int(np.flatnonzero(np.diff(t) <= 0)[0])
        raise RecordingError(path, f"beat times must increase ({t[k + 1]:g} after {t[k]:g})",
                             k + 3)
    if np.any(ibi <= 0):
        raise RecordingError(path, "an inter-beat interval is not positive")
    return start, t, ibi


def read_empatica_tags(path) -> np.ndarray:
    """``tags.csv`` -> button-press times [unix UTC s] (an empty file: no tags)."""
    path = Path(path)
    return np.array([_float(path, ln.split(",")[0], i + 1, "tag time")
                     for i, ln in enumerate(non_blank_lines(path))])


def tag_files(folder: Path) -> list[Path]:
    return sorted(f for f in folder.glob("tags*.csv") if not f.name.startswith("."))


def read_empatica_folder(folder, source: str = "hr"):
    """An E4 folder -> RawSource. ``source`` "hr": H from HR.csv (continuous, the E4's own
    averaging), beats from IBI.csv only for the agreement check; "ibi": H from IBI.csv's beats
    (gaps kept), HR.csv as the recorder's heart-rate channel to check against."""
    from baroinv.baroreflex.data.readers import RawSource

    folder = Path(folder)
    if source not in ("hr", "ibi"):
        raise ValueError(f"empatica source {source!r} is not 'hr' or 'ibi'")
    hr = read_empatica_hr_series(folder / "HR.csv") if (folder / "HR.csv").is_file() else None
    ibi = read_empatica_ibi(folder / "IBI.csv") if (folder / "IBI.csv").is_file() else None
    if source == "ibi" and ibi is None:
        raise RecordingError(folder, "no IBI.csv in this Empatica folder")
    if source == "hr" and hr is None:
        raise RecordingError(folder, "no HR.csv in this Empatica folder (try the IBI source)")
    starts = [x[0] for x in (hr, ibi) if x is not None]
    zero = min(starts)
    events = []
    for f in tag_files(folder):
        events += [(float(s - zero), "tag") for s in read_empatica_tags(f)]
    events.sort()
    meta = {"start_unix_s": zero, "empatica_source": source,
            "files": sorted(f.name for f in folder.iterdir() if f.suffix.lower() == ".csv")}
    hr_pair = None if hr is None else (hr[1] + hr[0] - zero, hr[2])
    raw = RawSource(folder.name, str(folder), f"empatica-{source}", events=events,
                    start_unix_s=zero, metadata=meta)
    from baroinv.baroreflex.data.extract import beats_from_intervals

    if source == "hr":
        raw.hr_series = hr_pair
        if ibi is not None:
            raw.reference_beats, raw.reference_measured = beats_from_intervals(
                ibi[1] + ibi[0] - zero, ibi[2])
    else:
        raw.beat_times, raw.beat_measured = beats_from_intervals(ibi[1] + ibi[0] - zero, ibi[2])
        raw.hr_channel = hr_pair
    return raw
