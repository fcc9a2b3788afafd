"""Where a run may write: refuse unsafe output locations, lock them, clear stale temporaries.

Every command that writes claims its output first, before any work starts:

* an output folder (``claim_output_dir``) must not be, or hold, any of the run's inputs
  (inputs are never written), must not be an existing file, and must be creatable and
  writable;
* while the claim is held, an exclusive ``fcntl`` lock on ``<folder>/.baroinv.lock`` keeps a
  second run from writing into the same folder (it is refused with one line instead of
  racing: last writer wins is not acceptable);
* under the lock, hidden ``.*.part`` temporaries left by a killed run (see
  :mod:`baroinv.baroreflex.data.atomic`) are removed: nothing else can be writing them.

A single output file (``claim_output_file``, e.g. a checkpoint) gets the same checks, with a
lock file ``.<name>.lock`` beside it so runs writing other files into that folder can go on.
Every problem raises :class:`OutputError` with one line naming the path.
"""

from __future__ import annotations

import contextlib
import fcntl
import os
from collections.abc import Iterable, Iterator
from pathlib import Path

from baroinv.baroreflex.messages import one_line

LOCK_NAME = ".baroinv.lock"
PART_GLOB = ".*.part"


class OutputError(ValueError):
    """An output location that cannot or must not be written. ``str(err)`` is one line."""

    def __init__(self, message: str):
        super().__init__(one_line(message))


def _real(path) -> Path:
    return Path(os.path.realpath(path))


def check_not_inputs(out: str | os.PathLike, inputs: Iterable[str | os.PathLike]) -> None:
    """Raise unless ``out`` is neither an input nor a folder holding one (symlinks resolved)."""
    target = _real(out)
    for item in inputs:
        real = _real(item)
        if real == target:
            raise OutputError(f"{out}: is also an input; inputs are never written, choose "
                              "another output")
        if real.is_relative_to(target):
            raise OutputError(f"{out}: holds the input {item}; inputs are never written, "
                              "choose another output folder")


def _make_dir(folder: Path) -> None:
    if folder.exists() and not folder.is_dir():
        raise OutputError(f"{folder}: is an existing file, not a folder")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as err:
        raise OutputError(f"{folder}: cannot create the folder ({err.strerror})") from None
    if not os.access(folder, os.W_OK | os.X_OK):
        raise OutputError(f"{folder}: folder is not writable")


@contextlib.contextmanager
def _locked(lock_path: Path, what: str) -> Iterator[None]:
    try:
        fd = os.open(lock_path, os.O_RDWR | os.O_CREAT, 0o666)
    except OSError as err:
        raise OutputError(f"{lock_path.parent}: cannot write there ({err.strerror})") from None
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise OutputError(f"{what}: another baroinv run is writing it; wait until it "
                              "finishes (or choose another output)") from None
        os.ftruncate(fd, 0)
        os.write(fd, f"{os.getpid()}\n".encode())
        yield
    finally:
        os.close(fd)  # releases the lock


def remove_stale_parts(folder: str | os.PathLike, pattern: str = PART_GLOB,
                       recursive: bool = True) -> list[Path]:
    """Delete temporaries matching ``pattern`` in ``folder`` and (``recursive``) its
    subfolders; call only under the folder's lock. Subfolders with their own lock file belong
    to other claims and are left alone. Returns the removed paths."""
    folder = Path(folder)
    removed = []
    for tmp in sorted(folder.glob(pattern)):
        with contextlib.suppress(FileNotFoundError, IsADirectoryError, PermissionError):
            tmp.unlink()
            removed.append(tmp)
    subs = folder.iterdir() if recursive else ()
    for sub in sorted(p for p in subs if p.is_dir() and not p.is_symlink()):
        if not (sub / LOCK_NAME).exists():
            removed += remove_stale_parts(sub, pattern)
    return removed


@contextlib.contextmanager
def claim_output_dir(out: str | os.PathLike, inputs: Iterable = ()) -> Iterator[Path]:
    """Check, create and lock the output folder ``out`` for the duration of the block."""
    out = Path(out)
    _make_dir(out)
    check_not_inputs(out, inputs)
    with _locked(out / LOCK_NAME, str(out)):
        remove_stale_parts(out)
        yield out


@contextlib.contextmanager
def claim_output_file(out: str | os.PathLike, inputs: Iterable = ()) -> Iterator[Path]:
    """Check and lock the single output file ``out`` (its folder is created if missing)."""
    out = Path(out)
    if out.is_dir():
        raise OutputError(f"{out}: is a folder; give a file name")
    if out.exists() and not out.is_file():
        raise OutputError(f"{out}: exists and is not a regular file")
    _make_dir(out.parent)
    check_not_inputs(out, inputs)
    with _locked(out.parent / f".{out.name}.lock", str(out)):
        remove_stale_parts(out.parent, f".{out.name}.*.part", recursive=False)
        yield out
