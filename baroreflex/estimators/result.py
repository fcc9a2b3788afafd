"""The result every estimator returns: :class:`Estimate`, its :class:`Status` and the
per-sample :class:`Flag` bits. Plain data: it neither scores, plots nor writes itself
(:mod:`baroinv.baroreflex.estimators.finish` scores, :mod:`baroinv.baroreflex.run.estimate_files`
writes and reads, :mod:`baroinv.baroreflex.run.plotting` draws).

Units: t [s], H [bpm], P and P_sp [mmHg], s dimensionless, Y [s^-2], D dimensionless.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import IntFlag, StrEnum

import numpy as np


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

#: The variables an estimate is scored on, each where the recording has its truth.
SCORED_VARIABLES = ("H", "P", "Psp")


class MetricsKeyError(KeyError):
    """A variable that ``Estimate.metrics`` holds no scores for; ``str()`` says why."""

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class Metrics(dict):
    """``Estimate.metrics``: variable ("H", "P", "Psp") -> its scores (dict).

    A dict like any other (``in``, ``get``, JSON), except that indexing a variable that was not
    scored raises :class:`MetricsKeyError` (a ``KeyError``) saying why, rather than a bare
    ``KeyError: 'Psp'``: a real recording has no set-point truth, and P only with a measured
    pressure. (A None for such a variable would fail one step later, at
    ``metrics["Psp"]["smape"]``, with a TypeError that hides the reason, and would change what
    the JSON holds.)
    """

    def __missing__(self, key):
        scored = ", ".join(map(str, self)) or "nothing"
        if not self:
            why = ("nothing was scored (the estimate failed, or was made without its "
                   "recording)")
        elif key in SCORED_VARIABLES:
            why = (f"the recording has no {key} truth to score against (real recordings have "
                   f"no set-point truth, and P only with a measured pressure); scored: {scored}")
        else:
            why = (f"not a scored variable (scored: {scored}; variables: "
                   f"{', '.join(SCORED_VARIABLES)})")
        raise MetricsKeyError(f"no metrics for {key!r}: {why}")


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

    def __setattr__(self, name, value):
        if name == "metrics" and isinstance(value, dict) and not isinstance(value, Metrics):
            value = Metrics(value)
        object.__setattr__(self, name, value)

    def __repr__(self) -> str:
        name = self.extra.get("recording") if isinstance(self.extra, dict) else None
        head = f"name={name!r}, " if name is not None else ""
        status = getattr(self.status, "name", self.status)
        return f"Estimate({head}method={self.method!r}, status={status}, {_span(self.t)})"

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


def _span(t) -> str:
    """'<n> samples, <duration> s at <median rate> Hz' of sample times ``t`` [s]."""
    t = np.asarray(t, float)
    n = t.size
    if n < 2:
        return f"{n} sample{'s' if n != 1 else ''}"
    step = float(np.median(np.diff(t)))
    rate = f" at {1.0 / step:.3g} Hz" if step > 0 else ""
    return f"{n} samples, {float(t[-1] - t[0]):.6g} s{rate}"


COLUMNS = ("t", "H", "P", "Psp", "s", "Y", "D", "flags")
BAND_COLUMNS = ("P_lo", "P_hi", "Psp_lo", "Psp_hi")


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
