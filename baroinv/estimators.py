"""The estimators behind ``baroinv solve --method``: one call shape for all of them.

Each entry maps a method name to ``(estimate_fn, config_class, config_section)`` where
``estimate_fn(recording, params=..., config=...) -> Estimate``.
"""

from __future__ import annotations

from baroreflex import algebraic_inverse


def registry() -> dict:
    from comparisons import smo
    from inverse_ocp import problem as ocp_problem
    from inverse_ocp import solve as ocp_solve
    from neural import solve as piisne_solve

    return {
        "algebraic": (algebraic_inverse.estimate, algebraic_inverse.AlgebraicConfig, "algebraic"),
        "ocp": (ocp_solve.estimate, ocp_problem.OCPConfig, "ocp"),
        "piisne": (piisne_solve.estimate, piisne_solve.PIISNESolveConfig, "piisne"),
        "smo": (smo.estimate, smo.SMOConfig, "smo"),
    }


def method_names() -> list[str]:
    return list(registry())
