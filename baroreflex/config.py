"""Typed configuration from TOML files, with a schema checked before any work starts.

A TOML file holds tables named after the config sections, e.g.::

    [params]
    H0_bpm = 90.0

    [algebraic.preprocess]
    savgol_window_s = 16.0

    [ocp.margins]
    eps_sat = 0.01

The schema is the dataclasses themselves (their fields and type annotations):

* an unknown section, sub-section or key is an error (a typo must not be ignored), and so
  is a top-level key that is not a table (:func:`check_sections`);
* a value of the wrong type is an error naming the key: ``true`` is not a number, ``"200"``
  is not an integer, ``1.5`` is not an integer, a number is not ``true``/``false``;
* every number must be finite and not negative: every number in these settings is a
  time, a rate, a count, a size, a tolerance or a weight. Dataclasses add their own
  checks (ranges, choices) in ``__post_init__``; a ``ValueError`` there is reported too.

Every problem raises :class:`ConfigError` with one line.
"""

from __future__ import annotations

import dataclasses
import math
import os
import stat
import tomllib
import types
import typing
from collections.abc import Iterable
from pathlib import Path

from baroinv.baroreflex.messages import one_line


class ConfigError(ValueError):
    """A bad configuration; ``str(err)`` is one line."""

    def __init__(self, message: str):
        super().__init__(one_line(message))


def load_toml(path) -> dict:
    path = Path(path)
    try:
        info = os.stat(path)
    except FileNotFoundError:
        raise ConfigError(f"{path}: file not found") from None
    except OSError as err:
        raise ConfigError(f"{path}: cannot read ({err.strerror})") from None
    if stat.S_ISDIR(info.st_mode):
        raise ConfigError(f"{path}: is a folder, not a TOML config file")
    if not stat.S_ISREG(info.st_mode):
        raise ConfigError(f"{path}: not a regular file (a device, FIFO or socket)")
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"{path}: not valid TOML ({err})") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{path}: not a UTF-8 text file (TOML expected)") from None
    except OSError as err:
        raise ConfigError(f"{path}: cannot read ({err.strerror})") from None


def check_sections(data: dict, known: Iterable[str], source="config") -> None:
    """Every top-level entry of ``data`` must be a table named in ``known``."""
    known = sorted(known)
    for key, value in data.items():
        if not isinstance(value, dict):
            raise ConfigError(f"{source}: top-level key {key!r} is not a section; settings "
                              f"go into tables ({', '.join(f'[{k}]' for k in known)})")
        if key not in known:
            raise ConfigError(f"{source}: unknown section [{key}] (known: "
                              f"{', '.join(f'[{k}]' for k in known)})")


def from_mapping(cls, data: dict, where: str = ""):
    """Build dataclass ``cls`` from ``data``, recursing into nested dataclass fields."""
    if not isinstance(data, dict):
        raise ConfigError(f"{where or cls.__name__}: expected a table, got "
                          f"{_shown(data)}")
    fields = {f.name: f for f in dataclasses.fields(cls)}
    unknown = set(data) - set(fields)
    if unknown:
        paths = _field_paths(cls)
        meant = [".".join(paths[k][0]) for k in sorted(unknown) if len(paths.get(k, [])) == 1]
        hint = f"; did you mean {', '.join(meant)}?" if meant else ""
        label = where.strip().rstrip(".") or cls.__name__
        raise ConfigError(f"{label}: unknown key(s) {', '.join(sorted(unknown))}"
                          f" (known: {', '.join(sorted(fields))}){hint}")
    hints = typing.get_type_hints(cls)
    kwargs = {}
    defaults = cls()
    for key, value in data.items():
        current = getattr(defaults, key)
        if dataclasses.is_dataclass(current):
            kwargs[key] = from_mapping(type(current), value, f"{where}{key}.")
        else:
            kwargs[key] = typed_value(value, hints.get(key, typing.Any), f"{where}{key}")
    try:
        return cls(**kwargs)
    except (TypeError, ValueError) as err:
        raise ConfigError(f"{where or cls.__name__}: {str(err).splitlines()[0]}") from None


def typed_value(value, hint, name: str):
    """``value`` checked against the annotation ``hint`` (rules in the module docstring)."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        problems = []
        for arg in (a for a in args if a is not type(None)):
            try:
                return typed_value(value, arg, name)
            except ConfigError as err:
                problems.append(str(err))
        raise ConfigError(problems[0] if len(problems) == 1 else
                          f"{name}: {_shown(value)} fits none of {hint}")
    if origin is tuple:
        if not isinstance(value, list | tuple):
            raise ConfigError(f"{name}: expected an array of {len(args)}, got {_shown(value)}")
        items = args[:1] * len(value) if len(args) == 2 and args[1] is Ellipsis else args
        if len(value) != len(items):
            raise ConfigError(f"{name}: expected {len(items)} values, got {len(value)}")
        return tuple(typed_value(v, a, f"{name}[{i}]") for i, (v, a) in
                     enumerate(zip(value, items, strict=True)))
    if dataclasses.is_dataclass(hint):
        return from_mapping(hint, value, f"{name}.")
    if hint is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{name}: expected true or false, got {_shown(value)}")
        return value
    if hint is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise ConfigError(f"{name}: expected an integer, got {_shown(value)}")
        return _non_negative(value, name)
    if hint is float:
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise ConfigError(f"{name}: expected a number, got {_shown(value)}")
        if not math.isfinite(value):
            raise ConfigError(f"{name}: {value} is not a finite number")
        return _non_negative(float(value), name)
    if hint is str:
        if not isinstance(value, str):
            raise ConfigError(f"{name}: expected a string, got {_shown(value)}")
        return value
    return value


def _non_negative(value, name):
    if value < 0:
        raise ConfigError(f"{name}: {value} is negative (a time, rate, count, size or weight "
                          "must be >= 0)")
    return value


def _shown(value) -> str:
    kind = {bool: "a boolean", str: "a string", int: "an integer", float: "a number",
            list: "an array", dict: "a table"}.get(type(value), type(value).__name__)
    text = repr(value) if not isinstance(value, bool) else str(value).lower()
    return f"{kind} ({text[:40]})"


def _field_paths(cls, prefix: tuple = ()) -> dict[str, list[tuple]]:
    """Every field name (and dotted path) of ``cls`` and its nested dataclasses -> the paths
    that reach it."""
    out: dict[str, list[tuple]] = {}

    def add(key, path):
        if path not in out.setdefault(key, []):
            out[key].append(path)

    defaults = cls()
    for f in dataclasses.fields(cls):
        path = (*prefix, f.name)
        add(f.name, path)
        add(".".join(path), path)
        current = getattr(defaults, f.name)
        if dataclasses.is_dataclass(current):
            for name, paths in _field_paths(type(current), path).items():
                for p in paths:
                    add(name, p)
    return out


def _replace_tree(obj, tree: dict):
    """``dataclasses.replace`` level by level, all changes of one level at once (so fields
    validated together, like a window and its overlap, may change together)."""
    changes = {}
    for name, sub in tree.items():
        changes[name] = _replace_tree(getattr(obj, name), sub) if isinstance(sub, dict) \
            else sub.value
    return dataclasses.replace(obj, **changes)


@dataclasses.dataclass(frozen=True)
class _Leaf:
    value: object


def override(cfg, **changes):
    """A copy of dataclass ``cfg`` with fields set by name, at any depth.

    A name may be a field's own name when it is unique in the tree (``lam``), or its dotted
    path (``problem.margins.eps_sat``), e.g. ``override(OCPConfig(), lam=0.1, P_min=None)``.
    Unknown or ambiguous names are a :class:`ConfigError`.
    """
    paths = _field_paths(type(cfg))
    tree: dict = {}
    for name, value in changes.items():
        found = paths.get(name, [])
        if not found:
            raise ConfigError(f"{type(cfg).__name__}: no setting named {name!r}")
        if len(found) > 1:
            options = ", ".join(".".join(p) for p in found)
            raise ConfigError(f"{type(cfg).__name__}: {name!r} is ambiguous ({options})")
        node = tree
        for part in found[0][:-1]:
            node = node.setdefault(part, {})
        node[found[0][-1]] = _Leaf(value)
    try:
        return _replace_tree(cfg, tree)
    except (TypeError, ValueError) as err:
        raise ConfigError(f"{type(cfg).__name__}: {err}") from None


def table_with(cls, table: dict, **named) -> dict:
    """A copy of the TOML-style ``table`` for dataclass ``cls`` with settings put at the path
    their name resolves to (as in :func:`override`), e.g. ``verbose`` -> ``solver.verbose``."""
    import copy

    out = copy.deepcopy(dict(table))
    paths = _field_paths(cls)
    for name, value in named.items():
        found = paths.get(name, [])
        if len(found) != 1:
            raise ConfigError(f"{cls.__name__}: no unique setting named {name!r}")
        node = out
        for part in found[0][:-1]:
            node = node.setdefault(part, {})
        node[found[0][-1]] = value
    return out


def has_setting(cls, name: str) -> bool:
    """Whether dataclass ``cls`` (at any depth) has exactly one setting called ``name``."""
    return len(_field_paths(cls).get(name, [])) == 1
