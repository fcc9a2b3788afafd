"""The model equations, written once.

Every function takes a math namespace ``xp`` that provides ``exp`` and ``log``
(``numpy``, ``casadi`` or ``torch``) so that numpy, CasADi and torch evaluate the very
same expressions. Units: H in s^-1, P and P_sp in mmHg, time in s.

    s   = T_p = 1 / (1 + exp(-alpha_sp (P - P_sp)))      T_s = 1 - s
    dH/dt = beta_H T_s / (1 + gamma T_p) - V_H T_p + delta_H (H0 - H)
    dP/dt = -P / (R_a (1 + alpha T_s) C_a) + H DeltaV / C_a
"""

from __future__ import annotations

import numpy as np
from baroinv.baroreflex.model.parameters import Parameters


def baroreflex_activation(P, Psp, p: Parameters, xp=np):
    """Parasympathetic activity s = T_p = sigma(P - P_sp), in (0, 1)."""
    return 1.0 / (1.0 + xp.exp(-p.alpha_sp * (P - Psp)))


def heart_rate_drive(s, p: Parameters):
    """Autonomic part of dH/dt as a function of s: beta_H (1-s)/(1+gamma s) - V_H s [s^-2]."""
    return p.beta_H * (1.0 - s) / (1.0 + p.gamma * s) - p.V_H * s


def pressure_decay_rate(s, p: Parameters):
    """a(s) = 1 / (R_a C_a (1 + alpha (1 - s))) [s^-1]."""
    return 1.0 / (p.R_a * p.C_a * (1.0 + p.alpha * (1.0 - s)))


def rates_given_activation(H, P, s, p: Parameters):
    """(f_H [s^-2], f_P [mmHg s^-1]) for a given activation s = T_p."""
    return heart_rate_drive(s, p) + p.delta_H * (p.H0 - H), -pressure_decay_rate(s, p) * P + p.b * H


def rates(H, P, Psp, p: Parameters, xp=np):
    """(dH/dt, dP/dt) = (f_H(x, u), f_P(x, u)) of the model, H [s^-1], P and P_sp [mmHg]."""
    return rates_given_activation(H, P, baroreflex_activation(P, Psp, p, xp), p)


def logit(s, xp=np):
    """log(s / (1 - s))."""
    return xp.log(s / (1.0 - s))


def casadi_rates(p: Parameters):
    """CasADi Function ``f(H, P, Psp) -> (dH, dP)`` of the same equations (SX, scalar)."""
    import casadi as ca

    H, P, Psp = ca.SX.sym("H"), ca.SX.sym("P"), ca.SX.sym("Psp")
    dH, dP = rates(H, P, Psp, p, xp=ca)
    return ca.Function("baroreflex_rates", [H, P, Psp], [dH, dP], ["H", "P", "Psp"], ["dH", "dP"])


def equilibrium(Psp: float, p: Parameters) -> tuple[float, float]:
    """Steady state (H [s^-1], P [mmHg]) for a constant set-point P_sp [mmHg].

    From dP/dt = 0, H = a(s) P / b; substituting into dH/dt = 0 leaves one equation
    in P, which is monotone and solved by bracketing.
    """
    from scipy.optimize import brentq

    def residual(P):
        s = baroreflex_activation(P, Psp, p)
        H = pressure_decay_rate(s, p) * P / p.b
        return heart_rate_drive(s, p) + p.delta_H * (p.H0 - H)

    P_eq = brentq(residual, 1e-6, 1e4, xtol=1e-13, rtol=1e-15, maxiter=500)
    s = baroreflex_activation(P_eq, Psp, p)
    return float(pressure_decay_rate(s, p) * P_eq / p.b), float(P_eq)
