"""Readers of real-recording formats into :class:`baroreflex.recording.Recording`."""

from baroreflex.readers.empatica import read_empatica_hr

__all__ = ["read_empatica_hr"]
