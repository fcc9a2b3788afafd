"""The result every estimator returns, and how it is written.

Files: ``<name>.csv`` with columns t,H,P,Psp,s,Y,D,flags (t s, H bpm, P/Psp mmHg,
s dimensionless, Y s^-2, D dimensionless, flags a bit mask) and ``<name>.json`` with
``method``, ``status``, ``message``, ``seconds``, ``iterations``, ``admissibility``,
``metrics`` (when ground truth exists), ``config`` and ``params``. Both are written
atomically and the JSON last, so a present JSON means a finished result.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from enum import IntFlag, StrEnum
from pathlib import Path

import numpy as np

from baroreflex.atomic import write_csv_atomic, write_text_atomic
from baroreflex.outputs import OutputError


class Flag(IntFlag):
    """Per-sample bits of ``Estimate.flags`` (the ``flags`` column of ``<name>.csv``)."""

    OUTSIDE_CLI = 1  # the data leave the left-invertibility conditions C_LI here
    OUTSIDE_A_STAB = 2  # outside the admissible set A_stab (s or |D| past its margin)
    DESPIKED = 4  # replaced by the Hampel despike: an artefact, given no weight
    GAP = 8  # borders a gap in t (``recording.gap_limit``): never interpolated over or scored
    NOMINAL_LEVELS = 16  # levels of P, P_sp rest on nominal H0/DeltaV (real data, uncalibrated)
    ON_BOUND = 32  # P at P_min or s at its A_stab margin for longer than BOUND_RUN_S
    #: the bits that mark a sample itself as unreliable (NOMINAL_LEVELS concerns the levels
    #: of the whole recording, not its samples)
    SAMPLE_PROBLEMS = OUTSIDE_CLI | OUTSIDE_A_STAB | DESPIKED | GAP | ON_BOUND

    def describe(self) -> str:
        return ", ".join(f.name.lower().replace("_", " ") for f in Flag if f in self) or "none"


class Status(StrEnum):
    """Outcome of one estimate; compares equal to its string value (as written to JSON)."""

    SUCCESS = "success"
    FLAGGED = "success_with_flags"
    FAILED = "failed"


FLAG_OUTSIDE_CLI = Flag.OUTSIDE_CLI
FLAG_OUTSIDE_A_STAB = Flag.OUTSIDE_A_STAB
FLAG_DESPIKED = Flag.DESPIKED
FLAG_GAP = Flag.GAP

#: An estimate on a bound (P at P_min, s at eps_sat or 1 - eps_sat) for longer than this [s]
#: is flagged ON_BOUND: the constraint, not the data, decides the values there.
BOUND_RUN_S = 5.0

STATUS_SUCCESS = Status.SUCCESS
STATUS_FLAGGED = Status.FLAGGED
STATUS_FAILED = Status.FAILED


@dataclass
class Estimate:
    """Reconstruction of one recording (bpm / mmHg at the boundary, see module docstring)."""

    t: np.ndarray
    H: np.ndarray
    P: np.ndarray
    Psp: np.ndarray
    s: np.ndarray
    Y: np.ndarray
    D: np.ndarray
    flags: np.ndarray
    method: str
    status: str
    message: str
    seconds: float = 0.0
    iterations: int | None = None
    admissibility: dict = field(default_factory=dict)
    metrics: dict = field(default_factory=dict)
    config: dict = field(default_factory=dict)
    params: dict = field(default_factory=dict)
    extra: dict = field(default_factory=dict)
    #: central credible band, when the method computes one: arrays under BAND_COLUMNS
    #: (P_lo, P_hi, Psp_lo, Psp_hi [mmHg]); its level and method go in ``extra["band"]``.
    bands: dict = field(default_factory=dict)

    def __post_init__(self):
        self.status = Status(self.status)

    @property
    def ok(self) -> bool:
        return self.status != STATUS_FAILED

    @property
    def any_flags(self) -> Flag:
        """Every flag raised somewhere in the recording, as one :class:`Flag`."""
        return Flag(int(np.bitwise_or.reduce(np.asarray(self.flags, int)))) \
            if len(self.flags) else Flag(0)

    def flagged(self, flag: Flag) -> np.ndarray:
        """Boolean mask of the samples carrying ``flag``."""
        return (np.asarray(self.flags, int) & int(flag)) != 0

    def to_frame(self):
        """The per-sample columns as a pandas DataFrame indexed by t [s]."""
        import pandas as pd

        data = {c: getattr(self, c) for c in COLUMNS} | dict(self.bands)
        return pd.DataFrame(data).set_index("t")

    def save(self, outdir: str | os.PathLike, name: str | None = None) -> tuple[Path, Path]:
        """Write ``<name>.csv`` and ``<name>.json`` (see :func:`write_estimate`)."""
        Path(outdir).mkdir(parents=True, exist_ok=True)
        return write_estimate(self, outdir, name or self.extra.get("recording", self.method))

    def plot(self, ax=None, recording=None, events=None):
        """Figure of H, P, P_sp and s (with ``recording``'s measured H and truth where it has
        them); ``ax``: four axes to draw into. Returns the figure; never changes the
        backend, so it shows inline in a notebook."""
        from baroreflex.plotting import plot_estimates

        return plot_estimates([self], recording, axes=ax, interactive=ax is None,
                              events=events)

    def diagnostics(self) -> dict:
        return {
            "method": self.method,
            "status": self.status,
            "message": self.message,
            "seconds": self.seconds,
            "iterations": self.iterations,
            "admissibility": self.admissibility,
            "metrics": self.metrics,
            "config": self.config,
            "params": self.params,
            **self.extra,
        }


def fail_if_not_finite(est: Estimate) -> Estimate:
    """Mark ``est`` failed when its P or P_sp is not finite anywhere (a diverged solver, a
    checkpoint with NaN weights): such a result is never written or scored."""
    if not est.ok:
        return est
    bad = ~(np.isfinite(est.P) & np.isfinite(est.Psp))
    if np.any(bad):
        est.status = STATUS_FAILED
        est.message = (f"the estimate is not finite at {int(bad.sum())} of {bad.size} samples "
                       f"(first at t = {est.t[np.argmax(bad)]:g} s); nothing is scored")
        est.metrics = {}
    return est


COLUMNS = ("t", "H", "P", "Psp", "s", "Y", "D", "flags")
BAND_COLUMNS = ("P_lo", "P_hi", "Psp_lo", "Psp_hi")


def estimate_paths(outdir: str | os.PathLike, name: str) -> tuple[Path, Path]:
    outdir = Path(outdir)
    return outdir / f"{name}.csv", outdir / f"{name}.json"


def check_replaceable(csv_path: Path) -> None:
    """Raise :class:`OutputError` if ``csv_path`` exists and is not an estimate file: a
    recording (or anything else) that happens to share the name is never replaced."""
    if not csv_path.exists():
        return
    try:
        with open(csv_path, encoding="utf-8", errors="replace") as fh:
            header = fh.readline(4096).strip()
    except OSError as err:
        raise OutputError(f"{csv_path}: cannot check the existing file ({err.strerror})") \
            from None
    if header.split(",")[:len(COLUMNS)] != list(COLUMNS):
        raise OutputError(f"{csv_path}: exists and is not an estimate (header {header[:60]!r});"
                          " it is never replaced")


def write_estimate(est: Estimate, outdir: str | os.PathLike, name: str) -> tuple[Path, Path]:
    """Write ``<name>.csv`` then ``<name>.json`` into ``outdir``, each atomically."""
    csv_path, json_path = estimate_paths(outdir, name)
    check_replaceable(csv_path)
    bands = [c for c in BAND_COLUMNS if c in est.bands]
    fmt = ["%.10g"] * (len(COLUMNS) - 1) + ["%d"] + ["%.10g"] * len(bands)
    write_csv_atomic(csv_path, (*COLUMNS, *bands),
                     [getattr(est, c) for c in COLUMNS] + [est.bands[c] for c in bands], fmt)
    write_text_atomic(json_path, json.dumps(_jsonable(est.diagnostics()), indent=2) + "\n")
    return csv_path, json_path


def read_estimate(outdir: str | os.PathLike, name: str) -> Estimate:
    """Read an estimate written by :func:`write_estimate`."""
    csv_path, json_path = estimate_paths(outdir, name)
    with open(csv_path, encoding="utf-8") as fh:
        header = fh.readline().strip().split(",")
    arr = np.loadtxt(csv_path, delimiter=",", skiprows=1, ndmin=2)
    diag = json.loads(json_path.read_text(encoding="utf-8"))
    cols = {c: arr[:, header.index(c)] for c in COLUMNS}
    cols["flags"] = cols["flags"].astype(int)
    bands = {c: arr[:, header.index(c)] for c in BAND_COLUMNS if c in header}
    known = {k: diag.pop(k) for k in list(diag) if k in Estimate.__dataclass_fields__}
    return Estimate(**cols, **known, extra=diag, bands=bands)


def _jsonable(obj):
    if isinstance(obj, dict):
        return {str(k): _jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, float) and not np.isfinite(obj):
        return None
    return obj


def finish_estimate(recording, *, method: str, t, H, P, Psp, s, Y, params, margins, config,
                    seconds: float, message: str = "", flags=None, admissibility=None,
                    check_admissibility: bool = True, s_data=None,
                    iterations: int | None = None, extra: dict | None = None,
                    metrics_config=None, P_min: float | None = None) -> Estimate:
    """The one finish step of every estimator: flags, status, admissibility, metrics.

    Args (arrays on the estimate's grid t [s]): H [bpm], P, Psp [mmHg], s, Y [s^-2].
        margins: the A_stab margins the method was given; samples outside C_LI / A_stab are
            flagged when ``check_admissibility`` (methods whose constraints guarantee it,
            like the OCP, pass False and report artefact runs through ``flags``).
        s_data: for methods that hold s inside A_stab (algebraic, static): the unclipped
            root the data give; C_LI / A_stab flags and the default report come from it.
        flags: method-specific per-sample bits (e.g. despiked samples), ORed in.
        admissibility: the method's own report of the *data* (e.g. from the raw root s);
            by default that of (s, Y) here.
        message: what the method says; a count of flagged samples is appended.
        metrics_config: a :class:`baroreflex.metrics.MetricsConfig` (default: the config's
            ``metrics`` field, else the defaults).
        P_min: the method's lower bound on P [mmHg], if it has one (for ON_BOUND).
    """
    from baroreflex.left_inverse import D as D_of
    from baroreflex.left_inverse import admissibility_of, in_A_stab, in_CLI
    from baroreflex.metrics import score_estimate
    from baroreflex.units import bpm_to_hz

    t, H, P, Psp, s, Y = (np.asarray(x, float) for x in (t, H, P, Psp, s, Y))
    bits = np.zeros(t.size, int) if flags is None else np.asarray(flags, int).copy()
    s_checked = s if s_data is None else np.asarray(s_data, float)
    if check_admissibility:
        bits |= np.where(in_CLI(s_checked, Y, params), 0, int(Flag.OUTSIDE_CLI))
        bits |= np.where(in_A_stab(s_checked, Y, params, margins), 0,
                         int(Flag.OUTSIDE_A_STAB))
    if admissibility is None:
        admissibility = admissibility_of(t, bpm_to_hz(H), Y, s_checked, params,
                                         margins).to_dict()
    elif hasattr(admissibility, "to_dict"):
        admissibility = admissibility.to_dict()
    on_bound = _long_runs(t, _at_bound(s, P, margins, P_min), BOUND_RUN_S)
    bits |= np.where(on_bound, int(Flag.ON_BOUND), 0)
    outside = (bits & int(Flag.OUTSIDE_CLI | Flag.OUTSIDE_A_STAB)) != 0
    n_out = int(outside.sum())
    notes = [message] if message else []
    if n_out:
        notes.append(f"{n_out} of {t.size} samples ({100 * n_out / t.size:.1f} %) outside "
                     f"A_stab or C_LI (eps_sat {margins.eps_sat:g}, eps_deg "
                     f"{margins.eps_deg:g}), flagged")
    elif not notes:
        notes.append("all samples inside A_stab")
    if on_bound.any():
        notes.append(f"on a bound (P at P_min or s at its margin) for "
                     f"{_seconds(t, on_bound):.1f} s in runs over {BOUND_RUN_S:g} s: the "
                     "constraint, not the data, sets the values there (flagged)")
    est = Estimate(t=t, H=H, P=P, Psp=Psp, s=s, Y=Y, D=D_of(s, Y, params), flags=bits,
                   method=method,
                   status=Status.FLAGGED if n_out or on_bound.any() else Status.SUCCESS,
                   message="; ".join(notes), seconds=seconds, iterations=iterations,
                   admissibility=admissibility,
                   config=config.to_dict() if hasattr(config, "to_dict") else dict(config or {}),
                   params=params.to_dict(), extra=dict(extra or {}))
    if metrics_config is None:
        metrics_config = getattr(config, "metrics", None)
    if recording is not None:
        est.metrics = score_estimate(recording, est, metrics_config)
    return est


def _at_bound(s, P, margins, P_min) -> np.ndarray:
    tol = 1e-3 * margins.eps_sat + 1e-6
    at = (s <= margins.eps_sat + tol) | (s >= 1.0 - margins.eps_sat - tol)
    if P_min is not None:
        at |= P <= P_min + 1e-3
    return at


def _long_runs(t, mask, min_s: float) -> np.ndarray:
    """``mask`` restricted to its runs lasting longer than ``min_s`` [s]."""
    from baroreflex.left_inverse import runs

    out = np.zeros(mask.size, bool)
    for a, b in runs(mask):
        if t[b - 1] - t[a] > min_s:
            out[a:b] = True
    return out


def _seconds(t, mask) -> float:
    dt = float(np.median(np.diff(t))) if t.size > 1 else 0.0
    return float(mask.sum()) * dt


def failed_estimate(t, *, method: str, message: str, params, config, seconds: float = 0.0,
                    admissibility=None, extra: dict | None = None) -> Estimate:
    """An estimate that did not succeed: NaN arrays, status FAILED and the reason."""
    t = np.asarray(t, float)
    nan = np.full(t.size, np.nan)
    if hasattr(admissibility, "to_dict"):
        admissibility = admissibility.to_dict()
    return Estimate(t=t, H=nan, P=nan, Psp=nan, s=nan, Y=nan, D=nan,
                    flags=np.zeros(t.size, int), method=method, status=Status.FAILED,
                    message=message, seconds=seconds, admissibility=admissibility or {},
                    config=config.to_dict() if hasattr(config, "to_dict") else dict(config or {}),
                    params=params.to_dict(), extra=dict(extra or {}))
