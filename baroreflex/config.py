"""Typed configuration from TOML files.

A TOML file holds tables named after the config sections, e.g.::

    [params]
    H0_bpm = 90.0

    [preprocess]
    savgol_window_s = 16.0

    [margins]
    eps_sat = 0.01

Unknown keys are errors (a typo must not be ignored silently).
"""

from __future__ import annotations

import dataclasses
import tomllib
from pathlib import Path


class ConfigError(ValueError):
    pass


def load_toml(path) -> dict:
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError:
        raise ConfigError(f"{path}: file not found") from None
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{path}: not valid TOML ({err})") from None


def from_mapping(cls, data: dict, where: str = ""):
    """Build dataclass ``cls`` from ``data``, recursing into nested dataclass fields."""
    if not isinstance(data, dict):
        raise ConfigError(f"{where or cls.__name__}: expected a table")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = set(data) - set(fields)
    if unknown:
        raise ConfigError(f"{where or cls.__name__}: unknown key(s) {', '.join(sorted(unknown))}")
    kwargs = {}
    defaults = cls()
    for key, value in data.items():
        current = getattr(defaults, key)
        if dataclasses.is_dataclass(current):
            kwargs[key] = from_mapping(type(current), value, f"{where}{key}.")
        elif isinstance(current, tuple):
            kwargs[key] = tuple(value)
        else:
            kwargs[key] = value
    try:
        return cls(**kwargs)
    except (TypeError, ValueError) as err:
        raise ConfigError(f"{where or cls.__name__}: {err}") from None
