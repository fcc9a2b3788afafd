"""The estimator registry: one :class:`Method` record per estimator, one call shape for all.

Every method is called as ``method.estimate(recording, params=..., config=...) -> Estimate``
with ``config`` an instance of ``method.config_class`` (a frozen dataclass, loaded from the
TOML table ``[<section>]``). Entries name their code as ``"module:attribute"`` and import it
on first use, so the registry sits in the physics core without importing the packages above
it (CasADi, PyTorch) until a method is actually run, and ``baroinv --help`` stays fast.

Third-party or notebook estimators join with :func:`register`. Registrations beyond the
built-in methods are also written to the environment (``BAROINV_EXTRA_METHODS``, JSON), so
worker processes started by spawn (:mod:`baroreflex.batch`) see them too.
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
    """

    name: str
    estimate_target: str
    config_target: str
    section: str
    summary: str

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
        raise ValueError(f"unknown method {name!r}; choose one of {', '.join(_REGISTRY)}") \
            from None


def names() -> list[str]:
    return list(_REGISTRY)


def all_methods() -> list[Method]:
    return list(_REGISTRY.values())


for _m in (
    Method("algebraic", "baroreflex.algebraic_inverse:estimate",
           "baroreflex.algebraic_inverse:AlgebraicConfig", "algebraic",
           "the paper's left-inverse: filtered H, dH/dt -> s -> P -> P_sp"),
    Method("ocp", "inverse_ocp.solve:estimate", "inverse_ocp.problem:OCPConfig", "ocp",
           "joint state-input recovery, IPOPT over collocation points, hard C_LI/A_stab"),
    Method("piisne", "neural.solve:estimate", "neural.solve:PIISNESolveConfig", "piisne",
           "physics-informed neural estimator: the shipped amortized network, or --weights "
           "(either kind)"),
    Method("piisne_amortized", "neural.solve:estimate_amortized",
           "neural.solve:PIISNESolveConfig",
           "piisne_amortized", "amortized PIISNE (windowed network trained on simulations, "
           "parameters as inputs), the shipped weights unless [piisne_amortized] weights"),
    Method("smo", "comparisons.smo:estimate", "comparisons.smo:SMOConfig", "smo",
           "sliding-mode observer with P_sp as a slowly varying state"),
    Method("static", "baroreflex.static_inverse:estimate",
           "baroreflex.static_inverse:StaticConfig", "static",
           "quasi-static inverse (dH/dt = dP/dt = 0): the floor a dynamic estimator must beat"),
    Method("ukf", "comparisons.ukf:estimate", "comparisons.ukf:UKFConfig", "ukf",
           "unscented Kalman filter + RTS smoother (filterpy), P_sp a random walk"),
    Method("wiener", "baroreflex.wiener_inverse:estimate",
           "baroreflex.wiener_inverse:WienerConfig", "wiener",
           "Wiener deconvolution of the linearised model, set-point spectrum from the data"),
):
    register(_m)
_BUILT_IN.update(_REGISTRY)
for _entry in _extra_from_environment():  # registered in a parent process
    try:
        register(Method(**_entry), replace=True)
    except TypeError:
        continue
