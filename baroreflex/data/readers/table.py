"""Beat and heart-rate tables: generic CSV / text files with a column mapping, and the RR-interval
exports of Polar, Kubios and Elite HRV.

Column mapping (``--columns t=time,rr=RR_ms``), keys and what the named column holds:

    beat    beat times [s]
    rr      RR intervals; unit from the column name ("ms"/"[ms]" or "[s]"/"_s"), else
            milliseconds when the median exceeds 20, seconds otherwise
    rr_ms   RR intervals [ms]            rr_s    RR intervals [s]
    t       with rr: the time [s] of the beat closing each interval (Empatica IBI style;
            an interval that does not start where the previous ended marks a gap);
            with h: the sample time [s]
    h       heart rate [bpm]

Without a mapping the header is searched for the names used by the exporters: ``beat_time``,
``rr_s``, ``rr_ms``, ``rr``, ``RR-interval [ms]`` (Polar Sensor Logger), ``rr`` next to ``date``
and ``since start`` (HRV Logger), ``IBI``; a file without a header with one numeric column is an
RR list (Elite HRV, Polar Flow and Kubios "RR" text exports: one interval per line), with two
columns (time [s], RR) as Kubios / HRVAS read them. Delimiters: comma, semicolon, tab or spaces.
Rows whose RR field is empty are gaps (the RR list resumes after them, never bridged).
"""

from __future__ import annotations

import csv
import re
from pathlib import Path

import numpy as np
from baroinv.baroreflex.data.readers.text import is_number, read_text
from baroinv.baroreflex.data.recording import RecordingError

MAPPING_KEYS = ("beat", "rr", "rr_ms", "rr_s", "t", "h")
_RR_NAMES = ("rr_ms", "rr_s", "rr", "rr-interval [ms]", "rr interval", "rr-interval", "ibi",
             "rri", "nn", "rr (ms)", "rr [ms]")
#: An RR column whose median exceeds this is in milliseconds (no human RR is 20 s long).
RR_MS_THRESHOLD = 20.0


def parse_column_mapping(text: str | None) -> dict[str, str]:
    """``"t=time,rr=RR_ms"`` -> {"t": "time", "rr": "RR_ms"}; unknown keys are an error."""
    if not text:
        return {}
    mapping = {}
    for part in text.split(","):
        key, sep, column = part.partition("=")
        key = key.strip().lower()
        if not sep or not column.strip():
            raise ValueError(f"--columns: {part.strip()!r} is not KEY=COLUMN")
        if key not in MAPPING_KEYS:
            raise ValueError(f"--columns: unknown key {key!r} (known: {', '.join(MAPPING_KEYS)})")
        mapping[key] = column.strip()
    if not ({"beat", "rr", "rr_ms", "rr_s", "h"} & set(mapping)):
        raise ValueError("--columns needs one of beat=, rr=, rr_ms=, rr_s= or h=")
    if "h" in mapping and "t" not in mapping:
        raise ValueError("--columns: h= needs t= (the sample times)")
    return mapping


def read_table(path: Path, mapping: dict[str, str] | None = None):
    """A beat / RR / heart-rate table -> RawSource."""
    from baroinv.baroreflex.data.readers import RawSource

    header, rows = _load(path)
    mapping = dict(mapping or {})
    if header is None:
        return _headerless(path, rows)
    lower = [h.strip().lower() for h in header]
    if not mapping:
        mapping = _guess_mapping(path, lower)
    col = {}
    for key, name in mapping.items():
        if name.strip().lower() not in lower:
            raise RecordingError(path, f"--columns: no column {name!r} (header: "
                                 f"{','.join(header)})", 1)
        col[key] = _numeric_column(path, rows, lower.index(name.strip().lower()), name)
    if "h" in col:
        t, h = col["t"], col["h"]
        keep = np.isfinite(t) & np.isfinite(h)
        _check_increasing(path, t[keep], "t")
        return RawSource(path.stem, str(path), "hr-table", hr_series=(t[keep], h[keep]))
    if "beat" in col:
        beats = col["beat"][np.isfinite(col["beat"])]
        _check_increasing(path, beats, "beat times")
        return RawSource(path.stem, str(path), "beat-table", beat_times=beats - beats[0])
    key = next(k for k in ("rr_ms", "rr_s", "rr") if k in col)
    rr = col[key] * _rr_scale(key, mapping[key], col[key])
    return _rr_source(path, rr, col.get("t"), "rr-table")


def _guess_mapping(path, lower: list[str]) -> dict[str, str]:
    if "beat_time" in lower:
        return {"beat": "beat_time"}
    for name in _RR_NAMES:
        if name in lower:
            mapping = {"rr_ms" if name == "rr_ms" else "rr_s" if name == "rr_s" else "rr": name}
            if "t" in lower and name != "ibi":
                mapping["t"] = "t"
            return mapping
    if "t" in lower and "h" in lower:
        raise RecordingError(path, "already a recording CSV (t, H): use it directly")
    raise RecordingError(path, "CSV needs a beat_time column [s] or rr_s / rr_ms (or map "
                         f"columns with --columns, e.g. rr=RR_ms) (header: {','.join(lower)})", 1)


def _rr_scale(key: str, name: str, rr: np.ndarray) -> float:
    n = name.lower()
    if key == "rr_ms" or re.search(r"(\[ms\]|\(ms\)|_ms\b|\bms\b)", n):
        return 1e-3
    if key == "rr_s" or re.search(r"(\[s\]|\(s\)|_s\b)", n):
        return 1.0
    finite = rr[np.isfinite(rr)]
    return 1e-3 if finite.size and np.median(finite) > RR_MS_THRESHOLD else 1.0


def _rr_source(path, rr: np.ndarray, t_end: np.ndarray | None, fmt: str):
    """RR intervals [s] (NaN = a gap) with optional closing-beat times -> RawSource."""
    from baroinv.baroreflex.data.extract import beats_from_intervals
    from baroinv.baroreflex.data.readers import RawSource

    if rr.size == 0 or not np.any(np.isfinite(rr)):
        raise RecordingError(path, "no RR intervals in this file")
    if np.any(rr[np.isfinite(rr)] <= 0):
        k = int(np.flatnonzero(np.isfinite(rr) & (rr <= 0))[0])
        raise RecordingError(path, f"RR interval {rr[k]:g} is not positive")
    if t_end is None:
        # consecutive intervals; an empty field is a missing interval of unknown length: it
        # is given the median length (so later beats keep their order) and marked a gap
        filled = np.where(np.isfinite(rr), rr, np.nanmedian(rr))
        beats = np.concatenate([[0.0], np.cumsum(filled)])
        measured = np.isfinite(rr)
        return RawSource(path.stem, str(path), fmt, beat_times=beats, beat_measured=measured,
                         metadata={"missing_intervals_given_median_length": int((~measured)
                                                                               .sum())})
    ok = np.isfinite(rr) & np.isfinite(t_end)
    t_end, rr = t_end[ok], rr[ok]
    _check_increasing(path, t_end, "interval times")
    beats, measured = beats_from_intervals(t_end, rr)
    origin = beats[0]
    return RawSource(path.stem, str(path), fmt, beat_times=beats - origin,
                     beat_measured=measured, metadata={"t_origin_s": float(origin)})


def _headerless(path, rows):
    try:
        data = np.array([[_to_float(c) for c in r] for r in rows], float)
    except ValueError:
        raise RecordingError(path, "an RR text file must hold numbers only (or a header row, "
                             "then numbers)") from None
    if data.ndim != 2 or data.shape[1] not in (1, 2):
        raise RecordingError(path, "an RR text file needs one column (RR) or two (time, RR)")
    if data.shape[1] == 1:
        return _rr_source(path, data[:, 0] * _rr_scale("rr", "", data[:, 0]), None, "rr-text")
    rr = data[:, 1] * _rr_scale("rr", "", data[:, 1])
    t = data[:, 0] * (1e-3 if np.nanmedian(np.diff(data[:, 0])) > RR_MS_THRESHOLD else 1.0)
    return _rr_source(path, rr, t, "rr-text")


def _load(path: Path):
    lines = [ln for ln in read_text(path).splitlines() if ln.strip()]
    if not lines:
        raise RecordingError(path, "file is empty")
    delim = _delimiter(lines[:20])
    if delim == " ":
        rows = [ln.split() for ln in lines]
    else:
        rows = [[c.strip() for c in r] for r in csv.reader(lines, delimiter=delim)]
    first_numeric = all(is_number(c) for c in rows[0] if c)
    if first_numeric:
        return None, rows
    return rows[0], rows[1:]


def _delimiter(lines):
    for d in (";", "\t", ","):
        if all(d in ln for ln in lines[1:] or lines):
            return d
    return "," if any("," in ln for ln in lines) else " "


def _numeric_column(path, rows, j, name):
    out = np.empty(len(rows))
    for i, r in enumerate(rows):
        cell = r[j] if j < len(r) else ""
        if not cell:
            out[i] = np.nan
            continue
        try:
            out[i] = float(cell)
        except ValueError:
            raise RecordingError(path, f"column {name}: {cell[:40]!r} is not a number",
                                 i + 2) from None
    if not np.all(np.isfinite(out) | np.isnan(out)):
        raise RecordingError(path, f"column {name} holds an infinite value")
    return out


def _check_increasing(path, t, what):
    if t.size < 2:
        raise RecordingError(path, f"fewer than two {what}")
    if np.any(np.diff(t) <= 0):
        k = int(np.flatnonzero(np.diff(t) <= 0)[0])
        raise RecordingError(path, f"{what} must be strictly increasing ({t[k + 1]:g} after "
                             f"{t[k]:g})", k + 3)


def _to_float(cell: str) -> float:
    return float(cell) if cell else np.nan
