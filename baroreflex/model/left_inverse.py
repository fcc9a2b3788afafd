"""Left-invertibility of the model (paper section IV).

With Y = dH/dt - delta_H (H0 - H) [s^-2], the heart-rate equation is the quadratic
    Q(s, Y) = V_H gamma s^2 + s (beta_H + V_H + gamma Y) + (Y - beta_H) = 0
in s = T_p. It has exactly one root in (0, 1) iff -V_H <= Y <= beta_H; D = dQ/ds must not
vanish. Conditions C_LI: D != 0, -V_H <= Y <= beta_H, s not in {0, 1}. The admissible set
A_stab tightens them to s in [eps_sat, 1 - eps_sat] and |D| >= eps_deg.

The functions here take a math namespace ``xp`` where they are also used by CasADi/torch.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from baroinv.baroreflex.model.parameters import Parameters
from baroinv.baroreflex.model.units import hz_to_bpm


def Y_of(H, dH, p: Parameters):
    """Y = dH/dt - delta_H (H0 - H) [s^-2], with H [s^-1] and dH/dt [s^-2]."""
    return dH - p.delta_H * (p.H0 - H)


def Q(s, Y, p: Parameters):
    """The quadratic whose admissible root is s."""
    return p.V_H * p.gamma * s**2 + s * (p.beta_H + p.V_H + p.gamma * Y) + (Y - p.beta_H)


def D(s, Y, p: Parameters):
    """D(s, Y) = dQ/ds = 2 V_H gamma s + beta_H + V_H + gamma Y."""
    return 2.0 * p.V_H * p.gamma * s + p.beta_H + p.V_H + p.gamma * Y


def dQ_dY(s, p: Parameters):
    """dQ/dY = gamma s + 1."""
    return p.gamma * s + 1.0


def s_dot(s, Y, Y_dot, p: Parameters):
    """ds/dt = -(gamma s + 1) / D(s, Y) * dY/dt (differentiating Q = 0 along trajectories)."""
    return -dQ_dY(s, p) / D(s, Y, p) * Y_dot


def admissible_root(Y, p: Parameters, xp=np):
    """The root of Q(., Y) that lies in [0, 1] when -V_H <= Y <= beta_H.

    Written as s = -2C / (B + sqrt(B^2 - 4AC)) (no cancellation for C <= 0, B > 0).
    Outside the admissible Y range it returns the continuation of the same branch (< 0 for
    Y > beta_H, > 1 for Y < -V_H), so callers can see how far off the data are.
    """
    A = p.V_H * p.gamma
    B = p.beta_H + p.V_H + p.gamma * Y
    C = Y - p.beta_H
    return -2.0 * C / (B + xp.sqrt(B * B - 4.0 * A * C))


def Y_of_s(s, p: Parameters):
    """Inverse of :func:`admissible_root`: Y = -heart_rate_drive(s) solved from Q(s, Y) = 0."""
    return (p.beta_H - p.V_H * p.gamma * s**2 - s * (p.beta_H + p.V_H)) / (1.0 + p.gamma * s)


def D_range(p: Parameters) -> tuple[float, float]:
    """Range of D over the admissible box s in [0, 1], Y in [-V_H, beta_H].

    D is affine in (s, Y) so its extremes are at the box corners: about [1.78, 2.65] for
    nominal parameters. A_stab is empty for eps_deg above the maximum.
    """
    corners = [D(s, Y, p) for s in (0.0, 1.0) for Y in (-p.V_H, p.beta_H)]
    return float(min(corners)), float(max(corners))


def D_range_on_curve(p: Parameters, eps_sat: float = 0.0) -> tuple[float, float]:
    """Range of D along the solution curve Y = Y(s), s in [eps_sat, 1 - eps_sat]."""
    s = np.linspace(eps_sat, 1.0 - eps_sat, 2001)
    d = D(s, Y_of_s(s, p), p)
    return float(d.min()), float(d.max())


def admissible_s_interval(p: Parameters, eps_sat: float, eps_deg: float,
                          n_grid: int = 20001) -> tuple[float, float] | None:
    """The set of s on the model's curve Y = Y(s) that satisfies A_stab, as an interval.

    On model trajectories Y = Y_of_s(s), so -V_H <= Y <= beta_H holds for every s in [0, 1]
    and A_stab reduces to s in [eps_sat, 1 - eps_sat] with D(s, Y(s)) >= eps_deg. Returns
    (s_lo, s_hi), or None when that set is empty. Raises if it is not one interval (the
    bounds could then not express it).
    """
    s = np.linspace(eps_sat, 1.0 - eps_sat, n_grid)
    ok = np.abs(D(s, Y_of_s(s, p), p)) >= eps_deg
    if not ok.any():
        return None
    idx = np.flatnonzero(ok)
    if idx[-1] - idx[0] + 1 != idx.size:
        raise ValueError("the admissible s set is not an interval for these parameters")
    return float(s[idx[0]]), float(s[idx[-1]])


@dataclass(frozen=True)
class Margins:
    """Margins of the admissible set A_stab: s in [eps_sat, 1-eps_sat], |D| >= eps_deg.

    Defaults from the stability study (``baroinv stability``, README "Stability"): its
    C_H-minimising operating point admitting 99 % of simulated samples is eps_sat = 0.16,
    eps_deg = 1.9. eps_deg = 1.9 is adopted (|D| >= 2.18 along the model's curve, so it
    never rejects model-consistent data with nominal parameters); eps_sat is not: real
    resting heart rates put s at 0.9-0.95 with nominal parameters, so 0.01 is used.
    """

    eps_sat: float = 0.01
    eps_deg: float = 1.9

    def __post_init__(self):
        if not 0 <= self.eps_sat < 0.5 or self.eps_deg < 0:
            raise ValueError("need 0 <= eps_sat < 0.5 and eps_deg >= 0")


def empty_A_stab_problems(config, p: Parameters, where: str = "") -> list[str]:
    """For every :class:`Margins` inside the dataclass ``config`` (at any depth) whose A_stab
    is empty with parameters ``p`` (eps_deg above the largest D on the model's curve for s
    in [eps_sat, 1 - eps_sat]), one line saying so; [] when all are usable."""
    import dataclasses

    if isinstance(config, Margins):
        d_max = D_range_on_curve(p, config.eps_sat)[1]
        if config.eps_deg > d_max:
            return [f"{where}eps_deg = {config.eps_deg:g} leaves A_stab empty: D is at most "
                    f"{d_max:.3g} on the model's curve for s in [{config.eps_sat:g}, "
                    f"{1 - config.eps_sat:g}] with these parameters (choose eps_deg <= "
                    f"{d_max:.3g})"]
        return []
    if not dataclasses.is_dataclass(config):
        return []
    return [line for f in dataclasses.fields(config)
            for line in empty_A_stab_problems(getattr(config, f.name), p,
                                              f"{where}{f.name}.")]


def in_CLI(s, Y, p: Parameters) -> np.ndarray:
    """Boolean mask: samples satisfying C_LI (D != 0, -V_H <= Y <= beta_H, 0 < s < 1)."""
    return (np.abs(D(s, Y, p)) > 0) & (Y >= -p.V_H) & (Y <= p.beta_H) & (s > 0) & (s < 1)


def in_A_stab(s, Y, p: Parameters, margins: Margins) -> np.ndarray:
    """Boolean mask: samples inside A_stab (and hence C_LI)."""
    return (
        in_CLI(s, Y, p)
        & (s >= margins.eps_sat)
        & (s <= 1.0 - margins.eps_sat)
        & (np.abs(D(s, Y, p)) >= margins.eps_deg)
    )


def longest_run(mask: np.ndarray) -> tuple[int, int]:
    """(start, length) of the longest run of True in ``mask``; (0, 0) if none."""
    m = np.concatenate([[False], np.asarray(mask, bool), [False]])
    edges = np.flatnonzero(np.diff(m.astype(np.int8)))
    if edges.size == 0:
        return 0, 0
    starts, stops = edges[::2], edges[1::2]
    k = int(np.argmax(stops - starts))
    return int(starts[k]), int(stops[k] - starts[k])


def runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """All runs of True as (start, stop) index pairs (stop exclusive)."""
    m = np.concatenate([[False], np.asarray(mask, bool), [False]])
    edges = np.flatnonzero(np.diff(m.astype(np.int8)))
    return list(zip(edges[::2].tolist(), edges[1::2].tolist(), strict=True))


@dataclass
class AdmissibilityReport:
    """How much of a recording satisfies the left-invertibility conditions.

    Fractions are of samples; times in s; the reachable band in bpm.
    """

    n_samples: int
    frac_Y_below: float  # Y < -V_H  (H falling faster / lower than the vagal limit allows)
    frac_Y_above: float  # Y > beta_H (H rising faster / higher than the sympathetic limit)
    frac_D_small: float  # |D| < eps_deg
    frac_s_saturated: float  # s outside [eps_sat, 1 - eps_sat]
    frac_outside_CLI: float
    frac_outside_A_stab: float
    longest_violation_s: float
    longest_violation_start_s: float
    frac_H_below_band: float
    frac_H_above_band: float
    reachable_band_bpm: tuple[float, float]
    D_range_box: tuple[float, float]
    margins: dict

    @property
    def frac_in_CLI(self) -> float:
        return 1.0 - self.frac_outside_CLI

    @property
    def frac_in_A_stab(self) -> float:
        return 1.0 - self.frac_outside_A_stab

    def to_dict(self) -> dict:
        d = asdict(self)
        d["frac_in_CLI"] = self.frac_in_CLI
        d["frac_in_A_stab"] = self.frac_in_A_stab
        return d

    def summary(self) -> str:
        lo, hi = self.reachable_band_bpm
        lines = [
            f"inside C_LI {100 * self.frac_in_CLI:.1f} %, inside A_stab "
            f"{100 * self.frac_in_A_stab:.1f} % of {self.n_samples} samples",
            f"  Y < -V_H {100 * self.frac_Y_below:.1f} %"
            f"   Y > beta_H {100 * self.frac_Y_above:.1f} %"
            f"   |D| < eps_deg {100 * self.frac_D_small:.1f} %"
            f"   s saturated {100 * self.frac_s_saturated:.1f} %",
            f"  H below reachable band ({lo:.1f} bpm) {100 * self.frac_H_below_band:.1f} %"
            f"   above ({hi:.1f} bpm) {100 * self.frac_H_above_band:.1f} %",
        ]
        if self.longest_violation_s > 0:
            lines.append(
                f"  longest violation of A_stab: {self.longest_violation_s:.1f} s from "
                f"t = {self.longest_violation_start_s:.1f} s"
            )
        return "\n".join(lines)


def admissibility_report(
    t, H, dH, p: Parameters, margins: Margins | None = None
) -> AdmissibilityReport:
    """Check C_LI and A_stab on (filtered) heart rate H [s^-1] and its derivative [s^-2]."""
    Y = Y_of(H, dH, p)
    return admissibility_of(t, H, Y, admissible_root(Y, p), p, margins)


def admissibility_of(
    t, H, Y, s, p: Parameters, margins: Margins | None = None
) -> AdmissibilityReport:
    """The report for already computed Y [s^-2] and s (e.g. by an estimator)."""
    m = margins or Margins()
    d = D(s, Y, p)
    inside_cli = in_CLI(s, Y, p)
    inside = in_A_stab(s, Y, p, m)
    start, length = longest_run(~inside)
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.0
    lo, hi = p.reachable_band_hz()
    return AdmissibilityReport(
        n_samples=int(len(t)),
        frac_Y_below=float(np.mean(Y < -p.V_H)),
        frac_Y_above=float(np.mean(Y > p.beta_H)),
        frac_D_small=float(np.mean(np.abs(d) < m.eps_deg)),
        frac_s_saturated=float(np.mean((s < m.eps_sat) | (s > 1 - m.eps_sat))),
        frac_outside_CLI=float(np.mean(~inside_cli)),
        frac_outside_A_stab=float(np.mean(~inside)),
        longest_violation_s=length * dt,
        longest_violation_start_s=float(t[start]) if length else 0.0,
        frac_H_below_band=float(np.mean(H < lo)),
        frac_H_above_band=float(np.mean(H > hi)),
        reachable_band_bpm=(hz_to_bpm(lo), hz_to_bpm(hi)),
        D_range_box=D_range(p),
        margins=asdict(m),
    )
