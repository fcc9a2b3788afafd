"""Atomic file output: write to a temporary file in the target folder, then rename.

A failed or interrupted run therefore never leaves a half-written result behind (a killed
one may leave a hidden ``.<name>.*.part``, removed by the next run:
``baroinv.baroreflex.run.outputs``).
Files get the mode a plain ``open`` would give: 0o666 less the umask.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path


def current_umask() -> int:
    """The process umask, read without changing it where Linux allows."""
    with contextlib.suppress(OSError, ValueError):
        with open("/proc/self/status", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("Umask:"):
                    return int(line.split()[1], 8)
    mask = os.umask(0o022)
    os.umask(mask)
    return mask


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike):
    """Yield a temporary path next to ``path``; rename it onto ``path`` on success only."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    try:
        os.fchmod(fd, 0o666 & ~current_umask())  # mkstemp makes 0600; outputs follow umask
    finally:
        os.close(fd)
    try:
        yield Path(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def write_text_atomic(path: str | os.PathLike, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def write_csv_atomic(path: str | os.PathLike, header, columns, formats) -> None:
    """Write equal-length ``columns`` under ``header`` as a CSV, atomically; ``formats`` are
    printf formats, one per column ("%.10g", "%d"). One formatting pass over the whole table
    (np.savetxt formats row by row, several times slower on 10^4-row estimates)."""
    import numpy as np

    data = np.column_stack([np.asarray(c, float) for c in columns])
    row = ",".join(formats) + "\n"
    body = (row * data.shape[0]) % tuple(data.ravel().tolist()) if data.size else ""
    write_text_atomic(path, ",".join(header) + "\n" + body)
