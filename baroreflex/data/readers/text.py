"""Text-file helpers shared by the readers: one clean error for unreadable files."""

from __future__ import annotations

from pathlib import Path

from baroinv.baroreflex.data.recording import RecordingError


def read_text(path: Path) -> str:
    """The file's text (UTF-8, a BOM dropped); RecordingError naming the file otherwise."""
    try:
        return Path(path).read_text(encoding="utf-8-sig")
    except UnicodeDecodeError:
        raise RecordingError(path, "not a UTF-8 text file") from None
    except OSError as err:
        raise RecordingError(path, f"cannot read ({err.strerror or type(err).__name__})") \
            from None


def non_blank_lines(path: Path) -> list[str]:
    """The file's lines, stripped, blank ones left out."""
    return [ln.strip() for ln in read_text(path).splitlines() if ln.strip()]


def is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True
