"""The key that decides whether a finished result may be reused.

A result is reused only when it was made by the same method, with the same configuration
(every setting, defaults included), the same model parameters, any calibration, the same
files it read beside the recording (weights, gains, cuff readings: by content), and the same
recording content. The key is the SHA-256 of those parts written as canonical JSON; it is
stored in ``<name>.json`` as ``result_key`` (with ``input_sha256``), and anything else found
there, a missing key included (results of older versions), means "redo".
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import numpy as np

#: Bumped when what an estimate means changes, so results of older versions are redone.
KEY_VERSION = 1


def file_sha256(path: str | os.PathLike) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def recording_sha256(rec) -> str:
    """Content of a recording as an estimator sees it: t, H and the optional P, Psp."""
    h = hashlib.sha256()
    for name in ("t", "H", "P", "Psp"):
        value = getattr(rec, name)
        h.update(name.encode())
        if value is not None:
            h.update(np.ascontiguousarray(value, dtype="<f8").tobytes())
    return h.hexdigest()


def result_key(method: str, config: dict, params: dict, input_sha256: str,
               files: dict | None = None, calibration: dict | None = None) -> str:
    """SHA-256 of the parts (``files`` maps a role to a path whose content is hashed)."""
    parts = {
        "version": KEY_VERSION,
        "method": method,
        "config": config,
        "params": params,
        "input": input_sha256,
        "files": {role: file_sha256(p) for role, p in sorted((files or {}).items()) if p},
        "calibration": calibration,
    }
    text = json.dumps(parts, sort_keys=True, default=str, allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()


def stored_key(json_path: str | os.PathLike) -> str | None:
    """The key recorded in a finished result, or None when absent or unreadable."""
    try:
        diag = json.loads(Path(json_path).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return diag.get("result_key") if isinstance(diag, dict) else None
