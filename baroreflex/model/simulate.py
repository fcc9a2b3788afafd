"""Forward simulation: given P_sp(t) on a grid, integrate the model for H and P.

Classical fourth-order Runge-Kutta on the input grid, vectorised over a batch of
recordings (the synthetic dataset simulates hundreds of envelopes at once). The input is
linearly interpolated at the half steps; with the dataset's 5 ms grid and smooth envelopes
this matches a tight ``solve_ivp`` reference to about 1e-9 relative (``tests/test_simulate.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from baroinv.baroreflex.model.equations import equilibrium, rates
from baroinv.baroreflex.model.parameters import Parameters


@dataclass
class Trajectory:
    """Simulated states on the output grid. H in s^-1, P and P_sp in mmHg, t in s."""

    t: np.ndarray
    H: np.ndarray
    P: np.ndarray
    Psp: np.ndarray


def simulate(
    t: np.ndarray,
    Psp: np.ndarray,
    params: Parameters | None = None,
    x0: tuple | None = None,
    keep_every: int = 1,
    progress=None,
) -> Trajectory:
    """Integrate the model driven by P_sp sampled on a uniform grid ``t``.

    Args:
        t: uniform time grid [s], shape (N,).
        Psp: set-point [mmHg], shape (N,) or (B, N) for a batch of B recordings.
        params: model parameters (nominal when omitted).
        x0: initial (H [s^-1], P [mmHg]), scalars or arrays of shape (B,). When omitted each
            recording starts at the equilibrium of its initial set-point.
        keep_every: return every k-th sample (the paper simulates at 5 ms and keeps 1 in 20).
        progress: optional callable receiving the fraction of the integration done since its
            last call (called about 100 times).

    Returns:
        A :class:`Trajectory` on ``t[::keep_every]`` with arrays shaped like ``Psp[..., ::k]``.
    """
    p = params or Parameters()
    t = np.asarray(t, dtype=float)
    Psp = np.asarray(Psp, dtype=float)
    squeeze = Psp.ndim == 1
    U = np.atleast_2d(Psp)
    if U.shape[1] != t.size or t.size < 2:
        raise ValueError("Psp must have the length of t (at least 2 samples)")
    dt = float(np.mean(np.diff(t)))
    if not np.allclose(np.diff(t), dt, rtol=1e-6, atol=1e-12):
        raise ValueError("simulate needs a uniform time grid")

    if x0 is None:
        eq = np.array([equilibrium(u0, p) for u0 in U[:, 0]])
        H, P = eq[:, 0].copy(), eq[:, 1].copy()
    else:
        H = np.broadcast_to(np.asarray(x0[0], dtype=float), U.shape[:1]).copy()
        P = np.broadcast_to(np.asarray(x0[1], dtype=float), U.shape[:1]).copy()

    kept = np.arange(0, t.size, keep_every)
    H_out = np.empty((U.shape[0], kept.size))
    P_out = np.empty_like(H_out)
    H_out[:, 0], P_out[:, 0] = H, P
    j = 1
    report_every = max(1, (t.size - 1) // 100)
    for k in range(t.size - 1):
        u0, u1 = U[:, k], U[:, k + 1]
        um = 0.5 * (u0 + u1)
        k1h, k1p = rates(H, P, u0, p)
        k2h, k2p = rates(H + 0.5 * dt * k1h, P + 0.5 * dt * k1p, um, p)
        k3h, k3p = rates(H + 0.5 * dt * k2h, P + 0.5 * dt * k2p, um, p)
        k4h, k4p = rates(H + dt * k3h, P + dt * k3p, u1, p)
        H = H + dt / 6.0 * (k1h + 2.0 * k2h + 2.0 * k3h + k4h)
        P = P + dt / 6.0 * (k1p + 2.0 * k2p + 2.0 * k3p + k4p)
        if j < kept.size and k + 1 == kept[j]:
            H_out[:, j], P_out[:, j] = H, P
            j += 1
        if progress is not None and (k + 1) % report_every == 0:
            progress(report_every / (t.size - 1))

    U_out = U[:, kept]
    if squeeze:
        return Trajectory(t[kept], H_out[0], P_out[0], U_out[0])
    return Trajectory(t[kept], H_out, P_out, U_out)
