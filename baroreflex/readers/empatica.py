"""Empatica E4 ``HR.csv``: row 1 start time (unix UTC s), row 2 sample rate (Hz), then HR in
bpm, one value per row (the E4 averages it over several seconds of its PPG)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from baroreflex.recording import Recording, RecordingError


def read_empatica_hr(path, name: str | None = None) -> Recording:
    """Read an Empatica ``HR.csv`` -> Recording with t [s from start] and H [bpm]."""
    path = Path(path)
    try:
        lines = [ln.strip() for ln in path.read_text(encoding="utf-8").splitlines()]
    except (OSError, UnicodeDecodeError) as err:
        raise RecordingError(path, f"cannot read ({err})") from None
    lines = [ln for ln in lines if ln]
    if len(lines) < 3:
        raise RecordingError(path, "an Empatica HR file needs a start time, a rate and values")
    try:
        start = float(lines[0].split(",")[0])
        fs = float(lines[1].split(",")[0])
    except ValueError:
        raise RecordingError(path, "rows 1-2 must hold the start time and the rate", 1) from None
    if not fs > 0:
        raise RecordingError(path, f"sample rate {fs:g} Hz is not positive", 2)
    values = np.empty(len(lines) - 2)
    for i, ln in enumerate(lines[2:]):
        try:
            values[i] = float(ln.split(",")[0])
        except ValueError:
            raise RecordingError(path, f"{ln!r} is not a number", i + 3) from None
    t = np.arange(values.size) / fs
    return Recording(
        t,
        values,
        name=name or path.parent.name or path.stem,
        metadata={"source": str(path), "format": "empatica-hr", "start_unix_s": start,
                  "fs_hz": fs},
    )
