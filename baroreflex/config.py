"""Typed configuration, one strict schema on every path: TOML files, the command line's
``--config FILE`` and flags, and the Python API's named overrides.

A TOML file holds tables named after the config sections, e.g.::

    [params]
    H0_bpm = 90.0

    [algebraic.preprocess]
    savgol_window_s = 16.0

    [ocp.problem.margins]
    eps_sat = 0.01

The schema is the frozen dataclasses themselves (their fields and type annotations), checked
by pydantic (v2, strict mode, extra keys forbidden) through a table type derived from each
dataclass; the dataclass is then built with ``dataclasses.replace`` so its own
``__post_init__`` checks (ranges, choices) run too:

* an unknown section, sub-section or key is an error (a typo must not be ignored), with a
  did-you-mean (difflib), and so is a top-level key that is not a table
  (:func:`check_sections`);
* a value of the wrong type is an error naming the key: ``true`` is not a number, ``"200"``
  and ``1.5`` are not integers, ``"no"`` and ``1`` are not ``true``/``false``; a field
  annotated ``Literal[...]`` takes only those values;
* every number must be finite and not negative: every number in these settings is a
  time, a rate, a count, a size, a tolerance or a weight. A field annotated
  ``Annotated[float, pydantic.Field(...)]`` has its own range instead.

Every problem raises :class:`ConfigError` with one line, the same line whichever path the
value came by (given the same location prefix: ``[ocp] `` for a TOML section).
pydantic is imported on first validation, not with this module (``baroinv --help`` stays fast).
"""

from __future__ import annotations

import dataclasses
import difflib
import functools
import operator
import os
import stat
import tomllib
import types
import typing
from collections.abc import Iterable
from pathlib import Path
from typing import Annotated, Any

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
    except RecursionError:  # tomllib parses nested arrays and tables recursively
        raise ConfigError(f"{path}: nested too deeply to be a config file") from None
    except UnicodeDecodeError:
        raise ConfigError(f"{path}: not a UTF-8 text file (TOML expected)") from None
    except ValueError as err:  # e.g. an integer past Python's 4300-digit conversion limit
        raise ConfigError(f"{path}: a value cannot be read ({err})") from None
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
            meant = difflib.get_close_matches(key, known, n=1)
            hint = f"; did you mean [{meant[0]}]?" if meant else ""
            raise ConfigError(f"{source}: unknown section [{key}] (known: "
                              f"{', '.join(f'[{k}]' for k in known)}){hint}")


# ----------------------------------------------------------------------------- the schema


def _unannotated(hint):
    return typing.get_args(hint)[0] if typing.get_origin(hint) is Annotated else hint


def _dataclass_in(hint) -> type | None:
    """The config dataclass a field annotated ``hint`` holds (alone or in a union), or None."""
    hint = _unannotated(hint)
    if dataclasses.is_dataclass(hint) and isinstance(hint, type):
        return hint
    if typing.get_origin(hint) in (typing.Union, types.UnionType):
        return next((a for a in map(_dataclass_in, typing.get_args(hint)) if a), None)
    return None


@functools.cache
def _hints(cls) -> dict:
    return typing.get_type_hints(cls, include_extras=True)


def _settable(cls) -> list[str]:
    return [f.name for f in dataclasses.fields(cls) if f.init]


@functools.cache
def _table_type(cls):
    """The table type pydantic checks for dataclass ``cls``: a TypedDict of its fields, every
    key optional (a missing one keeps its value), strict, unknown keys refused."""
    from pydantic import ConfigDict, with_config
    from typing_extensions import TypedDict

    hints = _hints(cls)
    fields = {name: _table_hint(hints.get(name, Any)) for name in _settable(cls)}
    table = TypedDict(f"{cls.__name__}Table", fields, total=False)
    return with_config(ConfigDict(strict=True, extra="forbid"))(table)


@functools.cache
def _adapter(cls):
    from pydantic import TypeAdapter

    return TypeAdapter(_table_type(cls))


def _table_hint(hint):
    """A field's annotation as the table type checks it (rules in the module docstring)."""
    from pydantic import Field

    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin is Annotated:  # the field declares its own constraints
        return hint
    if dataclasses.is_dataclass(hint):
        return _table_type(hint)
    if origin in (typing.Union, types.UnionType):
        return functools.reduce(operator.or_, map(_table_hint, args))
    if origin is tuple:
        return tuple[tuple(a if a is Ellipsis else _table_hint(a) for a in args)]
    if hint is int:
        return Annotated[int, Field(ge=0)]
    if hint is float:
        return Annotated[float, Field(ge=0, allow_inf_nan=False)]
    return hint


def _prepare(hint, value):
    """``value`` in the form the table type checks: arrays as tuples, NumPy scalars as Python
    numbers, a config object of the field's own class (exactly) as the table of its fields."""
    if getattr(value, "shape", None) == () and hasattr(value, "dtype"):
        value = value.item()
    cls = _dataclass_in(hint)
    if cls is not None:
        if type(value) is cls:  # a subclass is another schema: refused below
            value = {name: getattr(value, name) for name in _settable(cls)}
        if isinstance(value, dict):
            hints = _hints(cls)
            return {k: _prepare(hints.get(k, Any), v) for k, v in value.items()}
        return value
    if isinstance(value, list | tuple):
        return tuple(_prepare(Any, v) for v in value)
    return value


# ----------------------------------------------------------------------------- messages


def _location(where: str, path) -> str:
    return (where + ".".join(path)).rstrip(" .")


def _shown(value) -> str:
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return f"a {type(value).__name__} object"
    kind = {bool: "a boolean", str: "a string", int: "an integer", float: "a number",
            list: "an array", tuple: "an array", dict: "a table"}.get(type(value),
                                                                        type(value).__name__)
    text = repr(value) if not isinstance(value, bool) else str(value).lower()
    return f"{kind} ({text[:40]})"


def _walk(cls, loc) -> tuple[object, list[str]]:
    """The annotation at pydantic's error location ``loc`` and its dotted path."""
    hint, path = cls, []
    for part in loc:
        inner = _unannotated(hint)
        sub = _dataclass_in(hint)
        if isinstance(part, str) and sub is not None and part in _settable(sub):
            hint = _hints(sub).get(part, Any)
            path.append(part)
        elif isinstance(part, int) and typing.get_origin(inner) is tuple and path:
            args = typing.get_args(inner)
            hint = args[0] if len(args) == 2 and args[1] is Ellipsis else \
                args[min(part, len(args) - 1)]
            path[-1] += f"[{part}]"
    return hint, path


def _unknown_keys(cls, keys: list[str], label: str) -> str:
    """Unknown keys at the level of dataclass ``cls``, with what each was likely meant to
    be: the path of a setting of that name deeper down, else the closest name (difflib)."""
    paths = _field_paths(cls)
    unique = {name: found[0] for name, found in paths.items() if len(found) == 1}
    meant = []
    for key in keys:
        if key in unique:
            meant.append(".".join(unique[key]))
        elif close := difflib.get_close_matches(key, list(unique), n=1):
            meant.append(".".join(unique[close[0]]))
    hint = f"; did you mean {', '.join(dict.fromkeys(meant))}?" if meant else ""
    named = f"no setting{'s' if len(keys) > 1 else ''} named {', '.join(map(repr, keys))}"
    return f"{label}: {named} (known: {', '.join(sorted(_settable(cls)))}){hint}"


_LIMITS = {"greater_than": ">", "greater_than_equal": ">=", "less_than": "<",
           "less_than_equal": "<="}
_EXPECTED = {"int_type": "an integer", "float_type": "a number", "bool_type": "true or false",
             "string_type": "a string"}


def _problem(error: dict, hint) -> str:
    kind, value, ctx = error["type"], error.get("input"), error.get("ctx") or {}
    if kind in _EXPECTED:
        return f"expected {_EXPECTED[kind]}, got {_shown(value)}"
    if kind == "finite_number":
        return f"{value} is not a finite number"
    if kind == "greater_than_equal" and ctx.get("ge") == 0:
        return f"{value} is negative (a time, rate, count, size or weight must be >= 0)"
    if kind in _LIMITS:
        limit = next(iter(ctx.values()), "")
        return f"{value} must be {_LIMITS[kind]} {limit}"
    if kind == "literal_error":
        return f"expected one of {ctx.get('expected')}, got {_shown(value)}"
    if kind == "dict_type":
        sub = _dataclass_in(hint)
        what = f"a table of {sub.__name__} settings (or a {sub.__name__})" if sub else "a table"
        return f"expected {what}, got {_shown(value)}"
    args = typing.get_args(_unannotated(hint))
    fixed = not (len(args) == 2 and args[1] is Ellipsis)
    if kind == "tuple_type":
        return f"expected an array{f' of {len(args)}' if fixed else ''}, got {_shown(value)}"
    if kind in ("too_long", "too_short"):
        return f"expected {ctx.get('max_length', len(args))} values, got " \
               f"{ctx.get('actual_length')}"
    return f"{error['msg']}, got {_shown(value)}"


def _config_error(cls, err, where: str) -> ConfigError:
    """pydantic's ``ValidationError`` on a table for ``cls`` as one line: unknown keys first
    (a typo explains the rest), else the first problem."""
    errors = err.errors()
    extra = [e for e in errors if e["type"] == "extra_forbidden"]
    if extra:
        parent = extra[0]["loc"][:-1]
        keys = sorted(str(e["loc"][-1]) for e in extra if e["loc"][:-1] == parent)
        hint, path = _walk(cls, parent)
        return ConfigError(_unknown_keys(_dataclass_in(hint), keys, _location(where, path)))
    first = errors[0]
    loc = first["loc"]
    if first["type"] == "missing" and loc and isinstance(loc[-1], int):  # a short array
        hint, path = _walk(cls, loc[:-1])
        given = len(first["input"]) if isinstance(first["input"], tuple) else "fewer"
        return ConfigError(f"{_location(where, path)}: expected "
                           f"{len(typing.get_args(_unannotated(hint)))} values, got {given}")
    hint, path = _walk(cls, loc)
    return ConfigError(f"{_location(where, path)}: {_problem(first, hint)}")


# ----------------------------------------------------------------------------- building


def from_mapping(cls, data: dict, where: str = "", base=None):
    """Dataclass ``cls`` from the TOML-style table ``data`` (nested dicts for nested
    dataclasses), every value checked (module docstring). ``base``: the instance whose values
    the keys not in ``data`` keep (the defaults, ``cls()``, when None). ``where`` starts every
    message (e.g. ``"[ocp] "``; the class name when empty)."""
    where = where or f"{cls.__name__}."
    if not isinstance(data, dict):
        raise ConfigError(f"{_location(where, ())}: expected a table, got {_shown(data)}")
    from pydantic import ValidationError

    try:
        table = _adapter(cls).validate_python(_prepare(cls, data))
    except ValidationError as err:
        raise _config_error(cls, err, where) from None
    return _build(cls, table, cls() if base is None else base, where, ())


def _build(cls, table: dict, base, where: str, path: tuple):
    """``dataclasses.replace`` level by level, all changes of one level at once (so fields
    validated together, like a window and its overlap, may change together)."""
    hints = _hints(cls)
    changes = {}
    for key, value in table.items():
        sub = _dataclass_in(hints.get(key, Any))
        if sub is not None and isinstance(value, dict):
            current = getattr(base, key)
            changes[key] = _build(sub, value, current if isinstance(current, sub) else sub(),
                                  where, (*path, key))
        else:
            changes[key] = value
    try:
        return dataclasses.replace(base, **changes)
    except ConfigError:
        raise
    except (TypeError, ValueError) as err:
        raise ConfigError(f"{_location(where, path)}: {str(err).splitlines()[0]}") from None


@functools.cache
def _field_paths(cls, prefix: tuple = ()) -> dict[str, list[tuple]]:
    """Every setting name (and dotted path) of dataclass ``cls`` and the dataclasses its fields
    hold -> the paths that reach it."""
    out: dict[str, list[tuple]] = {}

    def add(key, path):
        if path not in out.setdefault(key, []):
            out[key].append(path)

    hints = _hints(cls)
    for name in _settable(cls):
        path = (*prefix, name)
        add(name, path)
        add(".".join(path), path)
        sub = _dataclass_in(hints.get(name, Any))
        if sub is not None:
            for key, paths in _field_paths(sub, path).items():
                for p in paths:
                    add(key, p)
    return out


def _resolved(paths: dict, name: str) -> list[tuple]:
    """The paths a setting ``name`` refers to: all that reach it, or the shallowest one where
    only one is shallowest (a config's own field before the fields of the configs it holds)."""
    found = paths.get(name, [])
    shallowest = [p for p in found if len(p) == min(map(len, found))] if found else []
    return shallowest if len(shallowest) == 1 else found


def _hint_at(cls, path) -> object:
    hint = cls
    for part in path:
        sub = _dataclass_in(hint)
        if sub is None or part not in _settable(sub):
            return Any
        hint = _hints(sub).get(part, Any)
    return hint


def override(cfg, where: str = "", /, **changes):
    """A copy of config object ``cfg`` with settings changed by name, checked as a TOML table
    with those settings would be (same rules, same messages).

    A name is a field's own name when it is unique in the tree (``lam``; a field of ``cfg``
    itself before the fields of the configs it holds) or its dotted path
    (``problem.margins.eps_sat``); a nested config takes a dict of its settings or an object
    of its class, e.g. ``override(OCPConfig(), lam=0.1, P_min=None, solver={"max_iter": 50})``.
    ``where`` starts every message (e.g. ``"[ocp] "``; the class name when empty).
    """
    if not dataclasses.is_dataclass(cfg) or isinstance(cfg, type):
        raise ConfigError(f"expected a config object (a dataclass instance), got {_shown(cfg)}")
    cls = type(cfg)
    where = where or f"{cls.__name__}."
    paths = _field_paths(cls)
    tree: dict = {}
    for name, value in changes.items():
        found = _resolved(paths, name)
        if len(found) > 1:
            options = ", ".join(".".join(p) for p in found)
            raise ConfigError(f"{_location(where, ())}: {name!r} is ambiguous ({options})")
        path = found[0] if found else tuple(name.split("."))
        node = tree
        for part in path[:-1]:
            if not isinstance(node.get(part), dict):
                node[part] = {}
            node = node[part]
        hint = _hint_at(cls, path)
        value = _prepare(hint, value)
        if isinstance(value, dict) and isinstance(node.get(path[-1]), dict) \
                and _dataclass_in(hint) is not None:
            _merge(node[path[-1]], value)
        else:
            node[path[-1]] = value
    return from_mapping(cls, tree, where, base=cfg)


def _merge(into: dict, more: dict) -> None:
    for key, value in more.items():
        if isinstance(value, dict) and isinstance(into.get(key), dict):
            _merge(into[key], value)
        else:
            into[key] = value


def has_setting(cls, name: str) -> bool:
    """Whether dataclass ``cls`` (at any depth) has exactly one setting called ``name``."""
    return len(_resolved(_field_paths(cls), name)) == 1
