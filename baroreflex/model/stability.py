"""The conservative stability constant C_H of the inverse I/O map (paper section V).

    ||u1 - u2||_inf <= C_H ||H1 - H2||_{W^{2,inf}},      u = P_sp, on a window I = [0, T]

    C_H = T [ L_a U K_sH + |b| + (L_log K_sdot + K_s K_sH) / |alpha_sp| ]

built term by term as the theorem's proof does, in the model's units (H in s^-1, t in s,
P_sp in mmHg). A_stab is the set of (s, Y) with s in [eps_sat, 1 - eps_sat],
Y in [-V_H, beta_H] (C_LI) and |D(s, Y)| >= eps_deg; suprema over it are taken numerically on
a fine grid (:class:`AStabGrid`), with closed forms where they exist (tested equal).

Bounds (beta in the paper): U >= ||u2||_inf [mmHg], M_Ydot >= ||dY2/dt||_inf [s^-3],
M_sdot >= ||ds2/dt||_inf [s^-1]; T the window length [s]. Defaults (:class:`Bounds`) were
derived from 50 noise-free simulated 1000 s recordings of the synthetic dataset
(``baroinv stability --derive-bounds``): the maxima observed there, rounded up
(measured: max |P_sp| 144.7 mmHg, max |dY/dt| 0.0541 s^-3, max |ds/dt| 0.0265 s^-1).
``REFERENCE_MARGINS`` are the 1st percentiles of min(s, 1-s) and |D| over the same samples.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from baroinv.baroreflex.model.equations import pressure_decay_rate
from baroinv.baroreflex.model.left_inverse import D, dQ_dY
from baroinv.baroreflex.model.parameters import Parameters


@dataclass(frozen=True)
class Bounds:
    """Boundedness quantities of the theorem (units in the module docstring)."""

    U: float = 150.0
    M_Ydot: float = 0.06
    M_sdot: float = 0.03
    T: float = 8.0  # 40 samples at 5 Hz, as in the paper

    def __post_init__(self):
        for name, value in asdict(self).items():
            if not value > 0:
                raise ValueError(f"{name} must be > 0, got {value}")

    def to_dict(self) -> dict:
        return asdict(self)


#: Margins that 99 % of the simulated dataset's samples satisfy (see module docstring).
REFERENCE_MARGINS = {"s_margin_p1": 0.185, "D_p1": 2.185}


class AStabGrid:
    """A fine (s, Y) grid over the C_LI box, for suprema over A_stab(eps_sat, eps_deg)."""

    def __init__(self, p: Parameters, n_s: int = 801, n_Y: int = 401):
        self.p = p
        self.s = np.linspace(0.0, 1.0, n_s)
        self.Y = np.linspace(-p.V_H, p.beta_H, n_Y)
        S, Yg = np.meshgrid(self.s, self.Y, indexing="ij")
        self.D = D(S, Yg, p)
        self.Q_Y = dQ_dY(S, p)
        self.grad_A = grad_A_abs_sum(S, Yg, p)

        self._sups: dict = {}

    def _rows(self, eps_sat: float) -> slice:
        lo = int(np.searchsorted(self.s, eps_sat - 1e-12, side="left"))
        hi = int(np.searchsorted(self.s, 1.0 - eps_sat + 1e-12, side="right"))
        return slice(lo, hi)

    def region(self, eps_sat: float, eps_deg: float) -> tuple[slice, np.ndarray]:
        rows = self._rows(eps_sat)
        return rows, np.abs(self.D[rows]) >= eps_deg

    def is_empty(self, eps_sat: float, eps_deg: float) -> bool:
        rows = self._rows(eps_sat)
        return rows.stop <= rows.start or float(np.abs(self.D[rows]).max()) < eps_deg

    def suprema(self, eps_sat: float, eps_deg: float) -> dict:
        """sup over A_stab of |Q_Y| and of |dA/ds| + |dA/dY| (cached per margins)."""
        key = (float(eps_sat), float(eps_deg))
        if key not in self._sups:
            if self.is_empty(eps_sat, eps_deg):
                raise EmptyAStab(eps_sat, eps_deg)
            rows, mask = self.region(eps_sat, eps_deg)
            self._sups[key] = {"Q_Y": float(np.abs(self.Q_Y[rows][mask]).max()),
                               "grad_A": float(self.grad_A[rows][mask].max())}
            if len(self._sups) > 100_000:
                self._sups.clear()
        return self._sups[key]


class EmptyAStab(ValueError):
    def __init__(self, eps_sat, eps_deg):
        super().__init__(f"A_stab is empty for eps_sat = {eps_sat:g}, eps_deg = {eps_deg:g}")


def A_of(s, Y, p: Parameters):
    """A(s, Y) = Q_Y / D, so that ds/dt = -A dY/dt."""
    return dQ_dY(s, p) / D(s, Y, p)


def grad_A_abs_sum(s, Y, p: Parameters):
    """|dA/ds| + |dA/dY| (closed form)."""
    d = D(s, Y, p)
    qy = dQ_dY(s, p)
    dA_ds = p.gamma / d - qy * 2.0 * p.V_H * p.gamma / d**2
    dA_dY = -qy * p.gamma / d**2
    return np.abs(dA_ds) + np.abs(dA_dY)


# --------------------------------------------------------------- the theorem's terms


def Gamma(grid: AStabGrid, eps_sat, eps_deg) -> float:
    """Gamma = sup_{A_stab} |Q_Y| (closed form: 1 + gamma (1 - eps_sat))."""
    return grid.suprema(eps_sat, eps_deg)["Q_Y"]


def L_sY(grid, eps_sat, eps_deg) -> float:
    """L_sY = Gamma / eps_deg (bound on |ds/dY|, as printed)."""
    return Gamma(grid, eps_sat, eps_deg) / eps_deg


def K_sH(grid, eps_sat, eps_deg) -> float:
    """K_sH = L_sY delta_H: ||Delta s|| <= K_sH ||Delta H||_{W2}."""
    return L_sY(grid, eps_sat, eps_deg) * grid.p.delta_H


def L_A(grid, eps_sat, eps_deg) -> float:
    """L_A = sup_{A_stab} (|dA/ds| + |dA/dY|)."""
    return grid.suprema(eps_sat, eps_deg)["grad_A"]


def K_sdot(grid, eps_sat, eps_deg, bounds: Bounds) -> float:
    """K_sdot = L_sY delta_H + L_A M_Ydot (K_sH + delta_H)."""
    dH = grid.p.delta_H
    return (L_sY(grid, eps_sat, eps_deg) * dH
            + L_A(grid, eps_sat, eps_deg) * bounds.M_Ydot * (K_sH(grid, eps_sat, eps_deg) + dH))


def L_log(eps_sat) -> float:
    """L_log = 1 / (eps_sat (1 - eps_sat))."""
    return 1.0 / (eps_sat * (1.0 - eps_sat))


def M_log(eps_sat) -> float:
    """M_log = log((1 - eps_sat) / eps_sat)."""
    return float(np.log((1.0 - eps_sat) / eps_sat))


def _s_range(eps_sat, n: int = 4001) -> np.ndarray:
    return np.linspace(eps_sat, 1.0 - eps_sat, n)


def L_frac2(eps_sat) -> float:
    """max over [eps_sat, 1 - eps_sat] of |d/ds 1/(s(1-s))| = |(2s-1)| / (s(1-s))^2."""
    s = _s_range(eps_sat)
    return float(np.max(np.abs(2.0 * s - 1.0) / (s * (1.0 - s)) ** 2))


def a_max(p: Parameters, eps_sat) -> float:
    """max a(s) over [eps_sat, 1 - eps_sat] (closed form: a(1 - eps_sat))."""
    return float(np.max(pressure_decay_rate(_s_range(eps_sat), p)))


def L_a(p: Parameters, eps_sat) -> float:
    """max |a'(s)| over [eps_sat, 1 - eps_sat]; a'(s) = alpha / (R_a C_a (1 + alpha (1-s))^2)."""
    s = _s_range(eps_sat)
    return float(np.max(p.alpha / (p.R_a * p.C_a * (1.0 + p.alpha * (1.0 - s)) ** 2)))


def K_s(p: Parameters, eps_sat, bounds: Bounds) -> float:
    """K_s = M_sdot L_frac2 + L_a M_log + a_max L_log."""
    return (bounds.M_sdot * L_frac2(eps_sat) + L_a(p, eps_sat) * M_log(eps_sat)
            + a_max(p, eps_sat) * L_log(eps_sat))


def stability_constant(grid: AStabGrid, eps_sat, eps_deg, bounds: Bounds | None = None) -> float:
    """C_H(eps_sat, eps_deg; U, M_Ydot, M_sdot, T). Raises EmptyAStab when A_stab is empty."""
    b = bounds or Bounds()
    p = grid.p
    ksh = K_sH(grid, eps_sat, eps_deg)
    inner = (L_a(p, eps_sat) * b.U * ksh + abs(p.b)
             + (L_log(eps_sat) * K_sdot(grid, eps_sat, eps_deg, b)
                + K_s(p, eps_sat, b) * ksh) / abs(p.alpha_sp))
    return b.T * inner


def terms(grid: AStabGrid, eps_sat, eps_deg, bounds: Bounds | None = None) -> dict:
    """Every intermediate of C_H at one operating point (for reports)."""
    b = bounds or Bounds()
    p = grid.p
    return {
        "Gamma": Gamma(grid, eps_sat, eps_deg), "L_sY": L_sY(grid, eps_sat, eps_deg),
        "K_sH": K_sH(grid, eps_sat, eps_deg), "L_A": L_A(grid, eps_sat, eps_deg),
        "K_sdot": K_sdot(grid, eps_sat, eps_deg, b), "L_log": L_log(eps_sat),
        "M_log": M_log(eps_sat), "L_frac2": L_frac2(eps_sat), "a_max": a_max(p, eps_sat),
        "L_a": L_a(p, eps_sat), "K_s": K_s(p, eps_sat, b), "|b|T": abs(p.b) * b.T,
        "C_H": stability_constant(grid, eps_sat, eps_deg, b),
    }


def sweep(grid: AStabGrid, eps_sat_values, eps_deg_values, bounds: Bounds | None = None):
    """C_H on the grid eps_sat x eps_deg; NaN where A_stab is empty."""
    out = np.full((len(eps_sat_values), len(eps_deg_values)), np.nan)
    for i, es in enumerate(eps_sat_values):
        for j, ed in enumerate(eps_deg_values):
            if not grid.is_empty(es, ed):
                out[i, j] = stability_constant(grid, es, ed, bounds)
    return out
