"""Atomic file output: write to a temporary file in the target folder, flush it to disk
(``fsync``), rename it onto the target, then flush the folder.

A failed or interrupted run therefore never leaves a half-written result behind (a killed
one may leave a hidden ``.<name>.*.part``, removed by the next run:
``baroinv.baroreflex.run.outputs``), and a file that is present is complete even after a
power loss or a crash of the machine: without the fsync before the rename a journalling file
system may commit the rename before the data, leaving an empty or truncated file under the
final name, which would break the promise that a present JSON means a finished result. The
folder's fsync after the rename makes the new name itself durable.
Files get the mode a plain ``open`` would give: 0o666 less the umask.
"""

from __future__ import annotations

import contextlib
import errno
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


def fsync_path(path: str | os.PathLike) -> None:
    """Flush the file at ``path`` (written and closed by whoever wrote it) to disk."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def fsync_folder(folder: str | os.PathLike) -> None:
    """Flush ``folder``'s entries (a rename into it) to disk; a no-op where folders cannot be
    opened (Windows) or the file system refuses fsync on them."""
    try:
        fd = os.open(folder, os.O_RDONLY | getattr(os, "O_DIRECTORY", 0))
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError as err:
        if err.errno not in (errno.EINVAL, errno.ENOTSUP, errno.EBADF):
            raise
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike):
    """Yield a temporary path next to ``path``; on success only, flush it to disk, rename it
    onto ``path`` and flush the folder. The caller may write the temporary by any means
    (``open``, ``savefig``, ``torch.save``) but must have closed it when the block ends."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    try:
        os.fchmod(fd, 0o666 & ~current_umask())  # mkstemp makes 0600; outputs follow umask
    finally:
        os.close(fd)
    try:
        yield Path(tmp)
        fsync_path(tmp)
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise
    fsync_folder(path.parent)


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
