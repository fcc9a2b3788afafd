"""Protocol events of a recording: ``<name>.events.csv`` beside it, columns ``t`` [s, on the
recording's time axis] and ``label`` (free text), one event per row, in time order."""

from __future__ import annotations

import csv
import io
import os
from pathlib import Path

from baroinv.baroreflex.data.atomic import write_text_atomic
from baroinv.baroreflex.data.recording import RecordingError


def events_path(recording_path: str | os.PathLike) -> Path:
    """``DIR/<name>.csv`` -> ``DIR/<name>.events.csv``."""
    p = Path(recording_path)
    return p.with_name(f"{p.stem}.events.csv")


def write_events_csv(events, path: str | os.PathLike) -> None:
    """Write [(t [s], label), ...] atomically, sorted by time."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["t", "label"])
    for t, label in sorted(events, key=lambda e: float(e[0])):
        w.writerow([f"{float(t):.3f}", str(label)])
    write_text_atomic(path, buf.getvalue())


def read_events_csv(path: str | os.PathLike) -> list[tuple[float, str]]:
    """Read ``<name>.events.csv`` -> [(t [s], label)]; a malformed file is one clean error."""
    path = Path(path)
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            rows = [r for r in csv.reader(fh) if r]
    except (OSError, UnicodeDecodeError) as err:
        raise RecordingError(path, f"cannot read events ({type(err).__name__})") from None
    if not rows or [c.strip() for c in rows[0][:2]] != ["t", "label"]:
        raise RecordingError(path, "an events file starts with the header t,label", 1)
    out = []
    for i, r in enumerate(rows[1:]):
        try:
            out.append((float(r[0]), r[1] if len(r) > 1 else ""))
        except ValueError:
            raise RecordingError(path, f"event time {r[0][:30]!r} is not a number",
                                 i + 2) from None
    return out


def events_beside(recording_path: str | os.PathLike) -> list[tuple[float, str]]:
    """The events of the ``<name>.events.csv`` beside ``recording_path``; [] where there is
    none or it cannot be read (events annotate a figure: they never stop an estimate)."""
    path = events_path(recording_path)
    if not path.is_file():
        return []
    try:
        return read_events_csv(path)
    except (OSError, RecordingError):
        return []


def events_of(recording) -> list[tuple[float, str]]:
    """The protocol events of ``recording``: ``metadata["events"]`` when set (a notebook can
    put [(t, label), ...] there), else those beside its source file (``metadata["source"]``,
    which :func:`baroinv.baroreflex.data.recording.read_recording_csv` records)."""
    meta = getattr(recording, "metadata", None) or {}
    if meta.get("events") is not None:
        return [(float(t), str(label)) for t, label in meta["events"]]
    source = meta.get("source")
    return events_beside(source) if source else []
