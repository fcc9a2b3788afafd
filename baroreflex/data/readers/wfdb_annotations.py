"""WFDB records read through the ``wfdb`` package: beat annotations and protocol events.

Beats come from the first beat annotator found (.wqrs, .atr, .qrs, .ecg); events from the
``anI`` annotator's notes (e.g. "Initiate slow tilt up"). A corrupted annotation file is
refused: annotation times must not decrease and must lie inside the record's length given in
the header (when the header gives one), so flipped bytes cannot make a 64-day recording.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from baroinv.baroreflex.data.recording import RecordingError

BEAT_ANNOTATORS = ("wqrs", "atr", "qrs", "ecg")
EVENT_ANNOTATORS = ("anI",)


def read_wfdb_annotations(path: Path):
    import wfdb
    from baroinv.baroreflex.data.readers import RawSource

    record = str(path.with_suffix(""))
    try:
        header = wfdb.rdheader(record)
    except Exception as err:  # wfdb raises many types for a malformed header
        raise RecordingError(path, f"not a readable WFDB header ({type(err).__name__})") \
            from None
    for beat_ext in BEAT_ANNOTATORS:
        if Path(f"{record}.{beat_ext}").is_file():
            ann = _read(path, record, beat_ext, header)
            break
    else:
        raise RecordingError(path, "WFDB record without beat annotations (.wqrs/.atr/.qrs)")
    fs = float(ann.fs or header.fs)
    beats = np.asarray(ann.sample, float) / fs
    events = []
    for ev_ext in EVENT_ANNOTATORS:
        if Path(f"{record}.{ev_ext}").is_file():
            ev = _read(path, record, ev_ext, header)
            events += [(s / float(ev.fs or header.fs), _label(note, sym))
                       for s, note, sym in zip(ev.sample, ev.aux_note, ev.symbol,
                                               strict=True)]
    start = None
    if header.base_date is not None and header.base_time is not None:
        import datetime as dt

        start = dt.datetime.combine(header.base_date, header.base_time).isoformat()
    meta = {"annotator": beat_ext, "comments": header.comments}
    if header.base_time is not None:
        meta["start_local"] = start or str(header.base_time)
    return RawSource(f"posture_{path.stem}", str(path), "wfdb-annotations",
                     beat_times=beats, events=events, metadata=meta)


def _label(note, symbol) -> str:
    """An event's text: its note, else its symbol (damaged files can hold neither)."""
    for text in (note, symbol):
        if isinstance(text, str) and text.strip():
            return text.strip()
    return ""


def _read(path, record, ext, header):
    import wfdb

    target = Path(f"{record}.{ext}")
    _check_definition_notes(target, record, ext)
    try:
        ann = wfdb.rdann(record, ext)
    except Exception as err:  # wfdb's parser fails in many ways on damaged bytes
        raise RecordingError(target, f"unreadable WFDB annotation file ({type(err).__name__})"
                             ) from None
    samples = np.asarray(ann.sample, dtype=np.int64)
    if samples.size and (np.any(np.diff(samples) < 0) or samples[0] < 0):
        raise RecordingError(target, "annotation times go backwards: the file is corrupt")
    length = getattr(header, "sig_len", None)
    if length and samples.size and samples[-1] > length:
        fs = float(ann.fs or header.fs)
        raise RecordingError(target, f"annotation at {samples[-1] / fs:.0f} s lies beyond the "
                             f"record's end ({length / fs:.0f} s): the file is corrupt")
    return ann


def _check_definition_notes(target: Path, record: str, ext: str) -> None:
    """Refuse a file whose header notes would hang ``wfdb.rdann``.

    wfdb 4.3's ``interpret_defintion_annotations`` never advances past a "## " note at sample
    0 that is neither the first time-resolution note nor a label-definition block; damaged
    bytes produce such notes, and rdann then loops forever. The same parsing steps that
    rdann uses are run here first and the notes it would loop on are checked.
    """
    from wfdb.io import annotation as wfann

    try:
        pairs = wfann.load_byte_pairs(record, ext, None)
        sample, label_store, _, _, _, aux_note = wfann.proc_ann_bytes(pairs, None)
        special, _ = wfann.get_special_inds(sample, label_store, aux_note)
    except Exception as err:  # wfdb's parser fails in many ways on damaged bytes
        raise RecordingError(target, f"unreadable WFDB annotation file ({type(err).__name__})"
                             ) from None
    fs_notes = 0
    for i in range(len(special)):
        note = aux_note[i] or ""
        if not note.startswith("## "):
            continue
        if wfann.rx_fs.findall(note):
            fs_notes += 1
            if fs_notes == 1:
                continue
        if note != "## annotation type definitions":
            raise RecordingError(target, f"malformed definition note {note[:30]!r}: the file "
                                 "is corrupt")
