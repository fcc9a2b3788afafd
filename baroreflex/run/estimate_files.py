"""An estimate on disk: ``<name>.csv`` and ``<name>.json``.

Files: ``<name>.csv`` with columns t,H,P,Psp,s,Y,D,flags (t s, H bpm, P/Psp mmHg,
s dimensionless, Y s^-2, D dimensionless, flags a bit mask; the band columns P_lo, P_hi,
Psp_lo, Psp_hi [mmHg] when the method computed a band) and ``<name>.json`` with
``method``, ``status``, ``message``, ``seconds``, ``iterations``, ``admissibility``,
``metrics`` (when ground truth exists), ``config`` and ``params``. Both are written
atomically and the JSON last, so a present JSON means a finished result.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
from baroinv.baroreflex.data.atomic import write_csv_atomic, write_text_atomic
from baroinv.baroreflex.data.recording import TIME_FORMAT
from baroinv.baroreflex.estimators.result import BAND_COLUMNS, COLUMNS, Estimate
from baroinv.baroreflex.run.outputs import OutputError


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
    fmt = [TIME_FORMAT] + ["%.10g"] * (len(COLUMNS) - 2) + ["%d"] + ["%.10g"] * len(bands)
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


def save_estimate(est: Estimate, outdir: str | os.PathLike, name: str | None = None
                  ) -> tuple[Path, Path]:
    """Write ``est`` into ``outdir`` (made if missing) as ``<name>.csv`` + ``<name>.json``;
    ``name`` defaults to the recording's name, else the method's."""
    Path(outdir).mkdir(parents=True, exist_ok=True)
    return write_estimate(est, outdir, name or est.extra.get("recording", est.method))
