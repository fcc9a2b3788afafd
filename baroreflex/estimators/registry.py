"""The estimator registry: one :class:`Method` record per estimator, one call shape for all.

Every method is called as ``method.estimate(recording, params=..., config=...) -> Estimate``
with ``config`` an instance of ``method.config_class`` (a frozen dataclass, loaded from the
TOML table ``[<section>]``). Entries name their code as ``"module:attribute"`` and import it
on first use, so the registry sits in the physics core without importing the packages above
it (CasADi, PyTorch) until a method is actually run, and ``baroinv --help`` stays fast.

The classical estimators are listed here; the OCP (``baroinv.inverse_ocp.method``) and the
neural estimators (``baroinv.neural.method``) declare their own records and join through the
``baroinv.methods`` entry points, so nothing here names a package above. Third-party
packages join the same way; notebook estimators with :func:`register`. Registrations beyond the
built-in methods are also written to the environment (``BAROINV_EXTRA_METHODS``, JSON), so
worker processes started by spawn (:mod:`baroinv.baroreflex.run.batch`) see them too.
"""

from __future__ import annotations

import importlib
import json
import os
from collections.abc import Callable
from dataclasses import asdict, dataclass

#: environment variable carrying registrations beyond the built-in methods to child processes
EXTRA_METHODS_VARIABLE = "BAROINV_EXTRA_METHODS"


def _resolve(target: str):
    module, _, attr = target.partition(":")
    return getattr(importlib.import_module(module), attr)


@dataclass(frozen=True)
class Method:
    """One registered estimator.

    Attributes:
        name: what ``--method`` and ``baroinv.estimate(method=...)`` accept.
        estimate_target, config_target: ``"module:attribute"`` of the estimate function and
            of its config dataclass.
        section: the TOML table holding its config.
        summary: one line for ``--help`` and reports.
        file_options: the files the method reads, as (option, config field) pairs: the CLI's
            ``--<option> FILE`` sets that field, and a result's reuse key covers the file's
            content (e.g. ``("weights", "weights")`` for a network's checkpoint).
    """

    name: str
    estimate_target: str
    config_target: str
    section: str
    summary: str
    file_options: tuple[tuple[str, str], ...] = ()

    def __post_init__(self):  # a record that came through JSON holds lists
        object.__setattr__(self, "file_options",
                           tuple((str(o), str(f)) for o, f in self.file_options))

    @property
    def estimate(self) -> Callable:
        return _resolve(self.estimate_target)

    @property
    def config_class(self) -> type:
        return _resolve(self.config_target)

    def default_config(self):
        return self.config_class()


_REGISTRY: dict[str, Method] = {}


_BUILT_IN: set[str] = set()


def register(method: Method, *, replace: bool = False) -> Method:
    """Add ``method`` to the registry (``replace=True`` to overwrite a name)."""
    if not isinstance(method, Method):
        raise TypeError(f"method: expected a baroinv.Method record, not "
                        f"{type(method).__name__} (Method(name, 'module:estimate', "
                        "'module:Config', section, summary))")
    if method.name in _REGISTRY and not replace:
        raise ValueError(f"a method named {method.name!r} is already registered")
    _REGISTRY[method.name] = method
    if (_BUILT_IN and method.name not in _BUILT_IN) or replace:
        extra = {m["name"]: m for m in _extra_from_environment()}
        extra[method.name] = asdict(method)
        os.environ[EXTRA_METHODS_VARIABLE] = json.dumps(list(extra.values()))
    return method


def unregister(name: str) -> None:
    """Remove a method added with :func:`register` (built-in methods stay)."""
    if name in _BUILT_IN:
        raise ValueError(f"{name!r} is a built-in method")
    _REGISTRY.pop(name, None)
    extra = [m for m in _extra_from_environment() if m.get("name") != name]
    os.environ[EXTRA_METHODS_VARIABLE] = json.dumps(extra)


def _extra_from_environment() -> list[dict]:
    try:
        entries = json.loads(os.environ.get(EXTRA_METHODS_VARIABLE, "[]"))
        return [e for e in entries if isinstance(e, dict)]
    except ValueError:
        return []


def get(name: str) -> Method:
    try:
        return _REGISTRY[name]
    except KeyError:
        hint = "" if ENTRY_POINTS_FOUND else (
            f" (no package declared {ENTRY_POINT_GROUP!r} entry points: install baroinv, "
            "e.g. pip install -e .)")
        raise ValueError(f"unknown method {name!r}; choose one of {', '.join(_REGISTRY)}"
                         f"{hint}") from None


def names() -> list[str]:
    return list(_REGISTRY)


def all_methods() -> list[Method]:
    return list(_REGISTRY.values())


#: the classical estimators of this package; the OCP and the neural estimators live in the
#: packages above and join through the ``baroinv.methods`` entry points (pyproject.toml)
CLASSICAL = (
    Method("algebraic", "baroinv.baroreflex.estimators.algebraic:estimate",
           "baroinv.baroreflex.estimators.algebraic:AlgebraicConfig", "algebraic",
           "the paper's left-inverse: filtered H, dH/dt -> s -> P -> P_sp"),
    Method("smo", "baroinv.baroreflex.estimators.smo:estimate",
           "baroinv.baroreflex.estimators.smo:SMOConfig", "smo",
           "sliding-mode observer with P_sp as a slowly varying state",
           (("gains", "gains_file"),)),
    Method("static", "baroinv.baroreflex.estimators.static:estimate",
           "baroinv.baroreflex.estimators.static:StaticConfig", "static",
           "quasi-static inverse (dH/dt = dP/dt = 0): the floor a dynamic estimator must beat"),
    Method("ukf", "baroinv.baroreflex.estimators.ukf:estimate",
           "baroinv.baroreflex.estimators.ukf:UKFConfig", "ukf",
           "unscented Kalman filter + RTS smoother (filterpy), P_sp a random walk"),
    Method("wiener", "baroinv.baroreflex.estimators.wiener:estimate",
           "baroinv.baroreflex.estimators.wiener:WienerConfig", "wiener",
           "Wiener deconvolution of the linearised model, set-point spectrum from the data"),
)


#: the entry-point group through which estimators of other packages join (the OCP and the
#: neural estimators of this project, and any third-party package)
ENTRY_POINT_GROUP = "baroinv.methods"


def _from_entry_points() -> list[Method]:
    from importlib.metadata import entry_points

    found = []
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        method = ep.load()
        if not isinstance(method, Method):
            raise TypeError(f"entry point {ep.name} = {ep.value!r} of group "
                            f"{ENTRY_POINT_GROUP!r} is not a baroinv Method")
        found.append(method)
    return found


#: False when no package declared a method (baroinv not installed: ``pip install -e .``)
ENTRY_POINTS_FOUND = False
_from_packages = _from_entry_points()
ENTRY_POINTS_FOUND = bool(_from_packages)
for _m in sorted((*CLASSICAL, *_from_packages), key=lambda m: m.name):
    register(_m)
_BUILT_IN.update(_REGISTRY)
for _entry in _extra_from_environment():  # registered in a parent process
    try:
        register(Method(**_entry), replace=True)
    except TypeError:
        continue
