"""Recordings: the in-memory type, the CSV contract, and validation.

CSV contract (UTF-8, header row): ``t`` seconds, strictly increasing; ``H`` bpm; optional
ground truth / references ``P`` mmHg and ``Psp`` mmHg. Extra columns are ignored.
Every problem raises :class:`RecordingError` with a one-line message that names the file,
the row (file line number, header = row 1) and what is wrong.
"""

from __future__ import annotations

import csv
import io
import math
import os
import stat
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from baroinv.baroreflex.data.atomic import write_csv_atomic
from baroinv.baroreflex.messages import one_line
from baroinv.baroreflex.model.units import HZ_SUSPECT_BPM, PLAUSIBLE_HR_BPM

MIN_SAMPLES = 10
#: A step between samples longer than max(GAP_MIN_S, GAP_MEDIAN_STEPS x the median step) is a
#: gap: nothing was recorded there. Estimators never interpolate over one; the solve path
#: splits the recording into segments at its gaps (``baroinv.baroreflex.run.segments``).
GAP_MIN_S = 5.0
GAP_MEDIAN_STEPS = 5.0
#: A median step longer than this cannot be heart-rate samples in seconds (the baroreflex
#: acts within seconds); it is what t in milliseconds looks like.
MAX_MEDIAN_STEP_S = 10.0
#: |t| beyond this many seconds (3000 years) is not a time of a recording.
MAX_ABS_T_S = 1e11
#: Heart rates outside this range cannot be bpm of a living human.
OPTIONAL_COLUMNS = ("P", "Psp")

# What the estimators assume of a recording (checked by Recording.assumption_problems; the
# estimators' own constants are named, and tests/test_api_rough_edges.py holds these to them).
#: The noise level of H and its colour (white or held over beats) come from the residual to a
#: local cubic over 2 s (estimators.noise: WINDOW_S, at least ORDER + 4 = 7 samples), on the
#: recording's own grid. Below 7 / 2 s = 3.5 Hz that window stretches and takes slow changes
#: of H for noise; the noise level weights the OCP's data term and sizes the bands, the colour
#: picks the smoothing candidates and turns the OCP's prior mean on or off.
NOISE_WINDOW_S = 2.0
NOISE_WINDOW_MIN_SAMPLES = 7
MIN_RATE_HZ = NOISE_WINDOW_MIN_SAMPLES / NOISE_WINDOW_S
#: The default Savitzky-Golay window of H, dH/dt, d2H/dt2 (PreprocessConfig.savgol_window_s);
#: the GCV window choice (estimators.adaptive.gcv_curve) considers a window only where three
#: of it fit the recording, so below 3 x 12 s the smoothing is chosen from short windows only,
#: and with the 12 s window the two ends (half a window each, one polynomial fit apiece) take
#: up over a third of the recording.
SMOOTHING_WINDOW_S = 12.0
SMOOTHING_WINDOWS_NEEDED = 3
MIN_DURATION_S = SMOOTHING_WINDOWS_NEEDED * SMOOTHING_WINDOW_S



def _real_column(value, column: str, name: str) -> np.ndarray:
    """``value`` as a float array, or a RecordingError: complex numbers, text or objects are
    not samples (numpy would drop an imaginary part with only a warning)."""
    arr = np.asarray(value)
    if arr.dtype.kind not in "biuf":
        raise RecordingError(name, f"column {column} holds {arr.dtype} values, not real numbers")
    return arr.astype(float, copy=False)


#: printf format of the time column of every CSV the tool writes: 15 significant digits keep
#: unix epoch seconds (1.7e9, as wearables export them) to 10 us, so absolute times survive
TIME_FORMAT = "%.15g"


class RecordingWarning(UserWarning):
    """A recording the estimators accept but whose rate or duration breaks what they
    assume (:meth:`Recording.assumption_problems`)."""


class RecordingError(ValueError):
    """Bad recording input. ``str(err)`` is one line: ``<file>: row <n>: <problem>``."""

    def __init__(self, source: str, problem: str, row: int | None = None):
        self.source, self.problem, self.row = one_line(source), one_line(problem), row
        where = f"{self.source}: row {row}: " if row is not None else f"{self.source}: "
        super().__init__(where + self.problem)


@dataclass
class Recording:
    """One heart-rate recording.

    Attributes:
        t: sample times [s], strictly increasing.
        H: heart rate [bpm].
        P: mean arterial pressure [mmHg] when known (ground truth or a measured reference).
        Psp: baroreflex set-point [mmHg] when known (simulated data only).
        name: identifier used for output file names.
        metadata: free-form provenance (source file, generator settings, ...).
    """

    t: np.ndarray
    H: np.ndarray
    P: np.ndarray | None = None
    Psp: np.ndarray | None = None
    name: str = "recording"
    metadata: dict = field(default_factory=dict)

    def __post_init__(self):
        for col in ("t", "H", *OPTIONAL_COLUMNS):
            value = getattr(self, col)
            if value is not None:
                setattr(self, col, _real_column(value, col, self.name))
        validate(self)

    def __len__(self) -> int:
        return self.t.size

    def __repr__(self) -> str:
        truth = [c for c in OPTIONAL_COLUMNS if getattr(self, c) is not None]
        has = f", with {', '.join(truth)}" if truth else ""
        return (f"Recording(name={self.name!r}, {self.t.size} samples, {self.duration:.6g} s "
                f"at {self.sampling_rate:.3g} Hz{has})")

    def to_frame(self):
        """The samples as a pandas DataFrame indexed by ``t`` [s], with columns ``H`` [bpm]
        and, where the recording has them, ``P`` and ``Psp`` [mmHg]."""
        import pandas as pd

        data = {"H": self.H} | {c: getattr(self, c) for c in OPTIONAL_COLUMNS
                                 if getattr(self, c) is not None}
        return pd.DataFrame(data, index=pd.Index(self.t, name="t"))

    def assumption_problems(self, *, calibration_window_s: float | None = None) -> list[str]:
        """One-line reasons why the estimators' assumptions fail on this recording (empty
        when none do): a median rate below :data:`MIN_RATE_HZ`, a duration below
        :data:`MIN_DURATION_S` or below ``calibration_window_s`` [s] (the window a calibration
        reads, when one is asked for). Such a recording is still estimated; the results rest
        on windows stretched or cut short."""
        out = []
        fs, T = self.sampling_rate, self.duration
        if fs < MIN_RATE_HZ:
            out.append(f"{self.name}: sampled at {fs:.3g} Hz, below {MIN_RATE_HZ:g} Hz: the "
                       f"{NOISE_WINDOW_S:g} s window that estimates the noise level and colour "
                       f"needs {NOISE_WINDOW_MIN_SAMPLES} samples, so it stretches to "
                       f"{NOISE_WINDOW_MIN_SAMPLES / fs:.3g} s and counts slow heart-rate "
                       "changes as noise (record at 5 Hz or more)")
        if T < MIN_DURATION_S:
            out.append(f"{self.name}: {T:.3g} s long, below {MIN_DURATION_S:g} s "
                       f"({SMOOTHING_WINDOWS_NEEDED} x the {SMOOTHING_WINDOW_S:g} s smoothing "
                       f"window): the smoothing window is chosen among windows up to "
                       f"{T / SMOOTHING_WINDOWS_NEEDED:.3g} s only, and with the "
                       f"{SMOOTHING_WINDOW_S:g} s window the two ends, half a window each "
                       "fitted by one polynomial, take up over a third of it")
        if calibration_window_s is not None and T < calibration_window_s:
            out.append(f"{self.name}: {T:.3g} s long, shorter than the "
                       f"{calibration_window_s:g} s calibration window: H0 and DeltaV are "
                       "calibrated on less data than that window assumes")
        return out

    def warn_assumptions(self, *, calibration_window_s: float | None = None,
                         stacklevel: int = 2) -> list[str]:
        """Warn (:class:`RecordingWarning`, one line each) for every
        :meth:`assumption_problems` reason, and return the reasons."""
        problems = self.assumption_problems(calibration_window_s=calibration_window_s)
        for problem in problems:
            warnings.warn(problem, RecordingWarning, stacklevel=stacklevel + 1)
        return problems

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    @property
    def sampling_rate(self) -> float:
        """Median sampling rate [Hz]."""
        return float(1.0 / np.median(np.diff(self.t)))

    def slice(self, start: int, stop: int, name: str | None = None) -> Recording:
        """Samples ``start:stop`` as a new recording (times kept as they are)."""
        pick = slice(start, stop)
        return Recording(
            self.t[pick],
            self.H[pick],
            None if self.P is None else self.P[pick],
            None if self.Psp is None else self.Psp[pick],
            name or self.name,
            dict(self.metadata),
        )


def validate(rec: Recording) -> None:
    """Raise :class:`RecordingError` unless ``rec`` satisfies the recording contract."""
    src = rec.metadata.get("source", rec.name)
    n = rec.t.size
    if rec.t.ndim != 1 or rec.H.shape != rec.t.shape:
        raise RecordingError(src, "t and H must be 1-D arrays of equal length")
    for col in OPTIONAL_COLUMNS:
        value = getattr(rec, col)
        if value is not None and value.shape != rec.t.shape:
            raise RecordingError(src, f"column {col} has {value.size} values, t has {n}")
    if n < MIN_SAMPLES:
        raise RecordingError(src, f"too few samples ({n}); at least {MIN_SAMPLES} are needed")
    for col in ("t", "H", *OPTIONAL_COLUMNS):
        value = getattr(rec, col)
        if value is not None and not np.all(np.isfinite(value)):
            k = int(np.flatnonzero(~np.isfinite(value))[0])
            raise RecordingError(src, f"column {col} is {value[k]} (not a finite number)", k + 2)
    if np.max(np.abs(rec.t)) > MAX_ABS_T_S:
        k = int(np.argmax(np.abs(rec.t)))
        raise RecordingError(src, f"t={rec.t[k]:g} is not a time of a recording (|t| above "
                             f"{MAX_ABS_T_S:g} s; t must be seconds)", k + 2)
    dt = np.diff(rec.t)
    if np.any(dt <= 0):
        k = int(np.flatnonzero(dt <= 0)[0]) + 1
        what = "duplicate" if dt[k - 1] == 0 else "decreasing"
        raise RecordingError(
            src,
            f"{what} time t={rec.t[k]:g} after t={rec.t[k - 1]:g} (t must be strictly increasing)",
            k + 2,
        )
    if np.median(dt) > MAX_MEDIAN_STEP_S:
        raise RecordingError(
            src, f"median step between samples is {np.median(dt):g} s: t looks like "
            "milliseconds, but must be seconds (divide t by 1000)")
    lo, hi = PLAUSIBLE_HR_BPM
    if np.all(rec.H < HZ_SUSPECT_BPM):
        raise RecordingError(
            src, f"every H value is below {HZ_SUSPECT_BPM:g}: H looks like Hz or beats/s, but "
            "must be bpm"
        )
    bad = (rec.H < lo) | (rec.H > hi)
    if np.any(bad):
        k = int(np.flatnonzero(bad)[0])
        raise RecordingError(
            src, f"H={rec.H[k]:g} bpm is outside the plausible range {lo:g}-{hi:g} bpm", k + 2
        )


def gap_limit(t: np.ndarray) -> float:
    """Longest step [s] between samples of ``t`` that is not a gap (see ``GAP_MIN_S``)."""
    return max(GAP_MIN_S, GAP_MEDIAN_STEPS * float(np.median(np.diff(t))))


def gap_starts(t: np.ndarray) -> np.ndarray:
    """Indices k with a gap between t[k] and t[k+1]."""
    t = np.asarray(t, float)
    if t.size < 2:
        return np.zeros(0, dtype=int)
    return np.flatnonzero(np.diff(t) > gap_limit(t))


def _parse_number(text: str, source, row: int, column: str) -> float:
    try:
        value = float(text)
    except ValueError:
        shown = text if text.strip() else "an empty field"
        raise RecordingError(source, f"column {column}: {shown!r} is not a number", row) from None
    if not math.isfinite(value):
        problem = f"column {column} is {text.strip()} (not a finite number)"
        raise RecordingError(source, problem, row)
    return value


def _read_rows(path: Path) -> tuple[list[list[str]], list[int]]:
    """Non-blank CSV rows of ``path`` and the file line number of each (header = line 1)."""
    try:
        info = os.stat(path)
    except FileNotFoundError:
        raise RecordingError(path, "file not found") from None
    except OSError as err:
        raise RecordingError(path, f"cannot read ({err.strerror})") from None
    if stat.S_ISDIR(info.st_mode):
        raise RecordingError(path, "is a folder, not a recording CSV")
    if not stat.S_ISREG(info.st_mode):  # a FIFO would block, /dev/zero never ends
        raise RecordingError(path, "not a regular file (a device, FIFO or socket); a "
                             "recording must be a CSV file")
    rows, lines = [], []
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            reader = csv.reader(fh)
            try:
                for row in reader:
                    if any(cell.strip() for cell in row):
                        rows.append(row)
                        lines.append(reader.line_num)
            except csv.Error as err:
                raise RecordingError(path, f"not a readable CSV ({err})",
                                     reader.line_num) from None
    except UnicodeDecodeError:
        raise RecordingError(path, "not a UTF-8 text file") from None
    except OSError as err:
        raise RecordingError(path, f"cannot read ({err.strerror})") from None
    return rows, lines


def _read_plain(path: Path, name: str | None) -> Recording | None:
    """The common case, read by numpy's C parser: a header line naming t and H once each,
    then rows of finite numbers only. None for anything else (blank or quoted fields, text,
    NaN, a ragged row, blank lines), which :func:`read_recording_csv` then reads row by row
    to name the line and the problem."""
    try:
        with open(path, encoding="utf-8-sig") as fh:
            header = [h.strip() for h in fh.readline().rstrip("\r\n").split(",")]
            body = fh.read()
    except (OSError, UnicodeDecodeError):
        return None
    if "t" not in header or "H" not in header or len(set(header)) != len(header) \
            or not body.strip() or "\n\n" in body or '"' in body:
        return None
    try:
        data = np.loadtxt(io.StringIO(body), delimiter=",", ndmin=2, comments=None)
    except ValueError:
        return None
    cols = {c: header.index(c) for c in ("t", "H", *OPTIONAL_COLUMNS) if c in header}
    if data.shape[1] != len(header) or data.shape[0] == 0 \
            or not np.isfinite(data[:, list(cols.values())]).all():
        return None
    try:
        return Recording(data[:, cols["t"]].copy(), data[:, cols["H"]].copy(),
                         *(data[:, cols[c]].copy() if c in cols else None
                           for c in OPTIONAL_COLUMNS),
                         name=name or path.stem, metadata={"source": str(path)})
    except RecordingError:
        return None  # the row-by-row reader names the file line


def read_recording_csv(path: str | os.PathLike, name: str | None = None) -> Recording:
    """Read and validate a recording CSV (contract in the module docstring).

    Rows are numbered as lines of the file (blank lines count); a row with more or fewer
    fields than the header and a header naming a column twice are refused.
    """
    path = Path(path)
    if path.is_file():
        plain = _read_plain(path, name)
        if plain is not None:
            return plain
    rows, lines = _read_rows(path)
    if not rows:
        raise RecordingError(path, "file is empty")
    header = [h.strip() for h in rows[0]]
    for required in ("t", "H"):
        if required not in header:
            raise RecordingError(
                path, f"missing required column '{required}' (header: {','.join(header)})",
                lines[0]
            )
    twice = sorted({h for h in header if h and header.count(h) > 1})
    if twice:
        raise RecordingError(path, f"column(s) {', '.join(twice)} appear more than once in "
                             "the header", lines[0])
    cols = {c: header.index(c) for c in ("t", "H", *OPTIONAL_COLUMNS) if c in header}
    values = {c: np.empty(len(rows) - 1) for c in cols}
    for i, row in enumerate(rows[1:]):
        line = lines[i + 1]
        if len(row) != len(header):
            raise RecordingError(
                path, f"has {len(row)} fields, the header has {len(header)}", line
            )
        for c, j in cols.items():
            values[c][i] = _parse_number(row[j], path, line, c)
    try:
        return Recording(
            values["t"],
            values["H"],
            values.get("P"),
            values.get("Psp"),
            name=name or path.stem,
            metadata={"source": str(path)},
        )
    except RecordingError as err:  # validate() counts rows from 2: map them to file lines
        if err.row is None or not 2 <= err.row < len(lines) + 1:
            raise
        raise RecordingError(err.source, err.problem, lines[err.row - 1]) from None


def write_recording_csv(rec: Recording, path: str | os.PathLike) -> None:
    """Write ``rec`` as a recording CSV, atomically."""
    cols = ["t", "H"] + [c for c in OPTIONAL_COLUMNS if getattr(rec, c) is not None]
    write_csv_atomic(path, cols, [getattr(rec, c) for c in cols],
                     [TIME_FORMAT] + ["%.10g"] * (len(cols) - 1))
