"""The Stress-Predict data set's protocol log (``Time_logs.xlsx`` beside the subject folders).

One row per subject (``S. ID.`` = S01, ...): the start and end of each phase as Excel day
fractions in Irish local time, and the session date as an Excel serial date. Phases in the
order of the protocol: Consent, Baseline/Questionniare (sic), Stroop Test, Relax, Interview,
Relax, Hyperventilation, Relax, Questionniare, Relax/Baseline. The log has one-minute
resolution; each boundary is moved to the nearest Empatica button press (tags) within
``SNAP_S`` when there is one, since the tags are the same boundaries to the second. Some
afternoon times are logged on a 12-hour clock (01:30 for 13:30), sometimes only the later
phases of a session; each boundary takes whichever reading lies nearer the button presses,
and the note counts them.

Events: ``"<phase> start"`` / ``"<phase> end"`` (phases numbered where a name repeats:
"Relax 1", "Relax 2", ...). Needs ``openpyxl`` (extra ``[readers]``); without it the events
are skipped with a note.
"""

from __future__ import annotations

import datetime as _dt
from pathlib import Path

import numpy as np

LOG_NAME = "Time_logs.xlsx"
SNAP_S = 90.0
LOCAL_ZONE = "Europe/Dublin"
_EXCEL_EPOCH = _dt.datetime(1899, 12, 30)


def time_log_events(subject_folder: Path) -> tuple[list[tuple[float, str]], str | None]:
    """([(unix UTC s, label)], note) for ``subject_folder`` from ``../Time_logs.xlsx``;
    ([], None) when there is no log, ([], note) when it cannot be used."""
    log = Path(subject_folder).parent / LOG_NAME
    if not log.is_file():
        return [], None
    try:
        import openpyxl
    except ImportError:
        return [], f"{log.name} not read: install openpyxl (pip install 'baroinv[readers]')"
    try:
        sheet = openpyxl.load_workbook(log, read_only=True, data_only=True).worksheets[0]
        rows = [list(r) for r in sheet.iter_rows(values_only=True)]
    except Exception as err:  # a damaged workbook: any openpyxl failure means unusable
        return [], f"{log.name} unreadable ({type(err).__name__})"
    subject = Path(subject_folder).name
    phases = _phase_columns(rows[0])
    date_col = next((j for j, v in enumerate(rows[0]) if str(v).strip() == "Date"), None)
    for row in rows[2:]:
        if row and str(row[0]).strip() == subject:
            break
    else:
        return [], f"{subject} not in {log.name}"
    date = row[date_col] if date_col is not None else None
    if isinstance(date, _dt.datetime):
        day = date
    elif isinstance(date, (int, float)):
        day = _EXCEL_EPOCH + _dt.timedelta(days=float(date))
    else:
        return [], f"{subject}: no session date in {log.name}"
    from zoneinfo import ZoneInfo

    zone = ZoneInfo(LOCAL_ZONE)
    tags = []
    for f in sorted(Path(subject_folder).glob("tags*.csv")):
        from baroinv.baroreflex.data.readers.empatica import read_empatica_tags

        tags += list(read_empatica_tags(f))
    tags = np.asarray(tags)
    logged = []
    for label, j in phases:
        for suffix, col in (("start", j), ("end", j + 1)):
            value = row[col]
            if isinstance(value, _dt.time):
                seconds = value.hour * 3600 + value.minute * 60 + value.second
            elif isinstance(value, (int, float)):
                seconds = float(value) * 86400.0
            else:
                continue
            local = _dt.datetime(day.year, day.month, day.day) + _dt.timedelta(seconds=seconds)
            logged.append((local.replace(tzinfo=zone).timestamp(), f"{label} {suffix}"))
    # afternoon times are sometimes logged on a 12-hour clock (01:30 for 13:30), even within
    # one session: each boundary takes the reading nearest the subject's button presses
    events, snapped, shifted = [], 0, 0
    for unix, label in logged:
        if tags.size and (np.min(np.abs(tags - (unix + 43200.0)))
                          < np.min(np.abs(tags - unix))):
            unix, shifted = unix + 43200.0, shifted + 1
        if tags.size:
            k = int(np.argmin(np.abs(tags - unix)))
            if abs(tags[k] - unix) <= SNAP_S:
                unix, snapped = float(tags[k]), snapped + 1
        events.append((unix, label))
    note = f"{len(events)} phase boundaries from {log.name}, {snapped} moved to a tag"
    if shifted:
        note += f", {shifted} logged on a 12-hour clock read as afternoon (+12 h)"
    return events, note


def add_time_log(raw, subject_folder) -> None:
    """Add the protocol phases of ``../Time_logs.xlsx`` to an Empatica subject's ``raw``
    events (seconds from ``raw.start_unix_s``) and say how they were read in its metadata."""
    log_events, note = time_log_events(subject_folder)
    zero = raw.start_unix_s
    raw.events = sorted(raw.events + [(float(s - zero), label) for s, label in log_events])
    if note:
        raw.metadata["time_log"] = note


def _phase_columns(header) -> list[tuple[str, int]]:
    """(label, start column) of each phase in the header row; repeated names numbered."""
    names = [(str(v).strip(), j) for j, v in enumerate(header) if v is not None and j >= 4
             and str(v).strip() not in ("Date", "Session ID")]
    counts: dict[str, int] = {}
    for name, _ in names:
        counts[name] = counts.get(name, 0) + 1
    seen: dict[str, int] = {}
    out = []
    for name, j in names:
        if counts[name] > 1:
            seen[name] = seen.get(name, 0) + 1
            name = f"{name} {seen[name]}"
        out.append((name, j))
    return out
