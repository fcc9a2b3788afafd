"""Readers of real-recording formats, dispatched by content (``read_sources``).

Each reader returns :class:`RawSource` objects (signals as recorded);
``baroinv.baroreflex.run.ingest``
turns them into recordings. Formats:

    LabChart MATLAB export (.mat with datastart/dataend/titles)   ECG, HR channel, finger BP
    CRSIDLab MATLAB object (.mat holding dataPkg.patientData)     ECG, ABP, the author's RR
    WFDB annotations (.hea + .wqrs/.atr/.qrs, via wfdb)            beat times, anI events
    EDF / EDF+ / BDF with an ECG channel (via pyedflib)            ECG, HR/BP channels, events
    Empatica E4 export folder (HR.csv, IBI.csv, tags*.csv),        heart rate or beats, events
        or one HR.csv / IBI.csv
    Beat / RR / heart-rate tables (.csv, .txt): Polar, Kubios,     beats (gaps kept)
        Elite HRV, HRV Logger exports, or any table through a
        column mapping (``baroinv.baroreflex.data.readers.table``)

Times of a source are seconds on its own clock; ``start_unix_s`` (when known) is the absolute
time of that clock's zero. Events are (t [s, same clock], label).
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from baroinv.baroreflex.data.readers.empatica import read_empatica_hr
from baroinv.baroreflex.data.recording import RecordingError

__all__ = ["RawSource", "read_empatica_hr", "read_sources", "list_sources"]

TABLE_SUFFIXES = (".csv", ".txt", ".rr", ".ibi")
EDF_SUFFIXES = (".edf", ".bdf")


@dataclass
class RawSource:
    """Signals of one recording as recorded (times in s from its start)."""

    name: str
    source: str
    fmt: str
    ecg: np.ndarray | None = None
    fs_ecg: float | None = None
    bp: np.ndarray | None = None  # mmHg waveform
    fs_bp: float | None = None
    hr_channel: tuple | None = None  # (t, bpm) from the recorder
    beat_times: np.ndarray | None = None  # annotated beats
    beat_measured: np.ndarray | None = None  # per interval: False = a gap, not an RR interval
    hr_series: tuple | None = None  # (t, bpm) when the source is heart rate already
    reference_beats: np.ndarray | None = None  # another party's beat times, for checking
    reference_measured: np.ndarray | None = None
    events: list = field(default_factory=list)  # (t [s], label)
    start_unix_s: float | None = None  # absolute time of t = 0, when the format records it
    metadata: dict = field(default_factory=dict)


def is_empatica_folder(path: Path) -> bool:
    return path.is_dir() and ((path / "HR.csv").is_file() or (path / "IBI.csv").is_file())


def list_sources(path) -> list[Path]:
    """The readable sources in ``path``: itself if a file or an Empatica folder, else the
    folder's .mat, .csv, .txt, .edf/.bdf, annotated .hea files and Empatica sub-folders (a
    header without beat annotations only describes a record and is skipped)."""
    from baroinv.baroreflex.data.readers.wfdb_annotations import BEAT_ANNOTATORS

    path = Path(path)
    if not path.is_dir() or is_empatica_folder(path):
        return [path]
    found = []
    for f in sorted(path.iterdir()):
        ext = f.suffix.lower()
        if f.name.startswith("."):
            continue
        if (ext in (".mat", *TABLE_SUFFIXES, *EDF_SUFFIXES) and f.is_file()) or (
                ext == ".hea" and any(f.with_suffix(f".{a}").is_file()
                                      for a in BEAT_ANNOTATORS)) or is_empatica_folder(f):
            found.append(f)
    if not found:
        raise RecordingError(path, "folder holds no recording this tool can read")
    return found


@contextlib.contextmanager
def _malformed_is_a_recording_error(path: Path, suffix: str):
    """A reader is handed untrusted bytes: whatever a third-party parser (scipy.io, wfdb,
    pyedflib, csv) raises on a malformed file means "this file cannot be read", said in the
    project's one error type with the file's name. Our own RecordingError passes as it is."""
    try:
        yield
    except RecordingError:
        raise
    except Exception as err:  # noqa: BLE001 - the boundary to untrusted file content
        detail = str(err).strip().splitlines()[0][:120] if str(err).strip() else ""
        raise RecordingError(path, f"not a readable {suffix.lstrip('.') or 'data'} source "
                             f"({type(err).__name__}{': ' + detail if detail else ''})") \
            from None


def read_sources(path, columns: dict | None = None, empatica_source: str = "hr"
                 ) -> list[RawSource]:
    """Read a file or a folder, choosing the reader by content. ``columns``: a column
    mapping for tables (see ``baroinv.baroreflex.data.readers.table``); ``empatica_source``: "hr" or
    "ibi" (see ``read_empatica_folder``)."""
    from baroinv.baroreflex.data.readers.empatica import read_empatica_folder
    from baroinv.baroreflex.data.readers.stress_predict import add_time_log

    path = Path(path)
    if path.is_dir():
        if is_empatica_folder(path):
            with _malformed_is_a_recording_error(path, "Empatica folder"):
                raw = read_empatica_folder(path, empatica_source)
                add_time_log(raw, path)  # the Stress-Predict protocol log, where there is one
                return [raw]
        return [raw for f in list_sources(path)
                for raw in read_sources(f, columns, empatica_source)]
    if not path.is_file():
        raise RecordingError(path, "no such file or folder")
    suffix = path.suffix.lower()
    with _malformed_is_a_recording_error(path, suffix):
        if suffix == ".mat":
            from baroinv.baroreflex.data.readers.matlab import read_mat

            return [read_mat(path)]
        if suffix == ".hea":
            from baroinv.baroreflex.data.readers.wfdb_annotations import read_wfdb_annotations

            return [read_wfdb_annotations(path)]
        if suffix in EDF_SUFFIXES:
            from baroinv.baroreflex.data.readers.edf import read_edf

            return [read_edf(path)]
        if suffix in TABLE_SUFFIXES:
            return [_table_source(path, columns)]
    raise RecordingError(path, f"unknown format '{suffix}' (expected .mat, .hea, .edf, .bdf, "
                         ".csv, .txt or an Empatica folder)")


def _table_source(path: Path, columns) -> RawSource:
    from baroinv.baroreflex.data.extract import beats_from_intervals
    from baroinv.baroreflex.data.readers.empatica import read_empatica_hr_series, read_empatica_ibi
    from baroinv.baroreflex.data.readers.table import read_table
    from baroinv.baroreflex.data.readers.text import is_number, read_text

    head = read_text(path).splitlines()[:2]
    first = [c.strip() for c in head[0].split(",")] if head else []
    if not columns and len(first) == 2 and first[1].upper() == "IBI" and is_number(first[0]):
        start, t, ibi = read_empatica_ibi(path)
        beats, measured = beats_from_intervals(t, ibi)
        return RawSource(path.stem, str(path), "empatica-ibi", beat_times=beats,
                         beat_measured=measured, start_unix_s=start)
    if (not columns and len(head) >= 2 and len(first) == 1 and is_number(first[0])
            and is_number(head[1]) and float(head[1]) < 1000 and float(first[0]) > 1e8):
        start, t, hr = read_empatica_hr_series(path)
        return RawSource(path.parent.name or path.stem, str(path), "empatica-hr",
                         hr_series=(t, hr), start_unix_s=start)
    return read_table(path, columns)
