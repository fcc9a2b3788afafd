"""Forward simulation: given P_sp(t) on a grid, integrate the model for H and P.

Classical fourth-order Runge-Kutta on the input grid (:func:`rk4_step`, the one RK4 of the
project; the UKF steps its sigma points with it too). The input is linearly interpolated at
the half steps; with the dataset's 5 ms grid and smooth envelopes this matches a tight
``solve_ivp`` reference to about 1e-9 relative (``tests/test_simulate.py``).

Two engines evaluate the same step. A small batch runs one recording at a time through a
CasADi function of :data:`CHUNK_STEPS` unrolled steps, accumulated over the grid in CasADi's
virtual machine (about 2 us a step); a large batch runs numpy over the whole batch at once,
whose cost per step is mostly per-operation overhead shared by the batch. The two agree to
rounding (``tests/test_simulate.py``).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from types import SimpleNamespace

import numpy as np
from baroinv.baroreflex.model.equations import equilibrium, rates
from baroinv.baroreflex.model.parameters import Parameters

ENGINES = ("auto", "casadi", "numpy")
#: batches of fewer recordings than this use the CasADi engine under ``engine="auto"``
CASADI_BELOW = 64
#: RK4 steps unrolled in one CasADi function
CHUNK_STEPS = 20
#: the parameter attributes the model equations read, in the CasADi functions' input order
_RATE_PARAMS = ("alpha_sp", "beta_H", "gamma", "V_H", "delta_H", "H0", "R_a", "C_a", "alpha", "b")


@dataclass
class Trajectory:
    """Simulated states on the output grid. H in s^-1, P and P_sp in mmHg, t in s."""

    t: np.ndarray
    H: np.ndarray
    P: np.ndarray
    Psp: np.ndarray


def rk4_step(H, P, u0, u1, dt, p, xp=np):
    """One classical RK4 step of the model from (H [s^-1], P [mmHg]) over ``dt`` [s].

    The set-point is ``u0`` at the step's start, ``u1`` at its end and their mean at the half
    step [mmHg] (``u0 = u1`` holds it over the step). Works on numpy arrays of any matching
    shape and on CasADi symbols (``xp=casadi``). Returns (H, P) at the step's end.
    """
    um = 0.5 * (u0 + u1)
    k1h, k1p = rates(H, P, u0, p, xp)
    k2h, k2p = rates(H + 0.5 * dt * k1h, P + 0.5 * dt * k1p, um, p, xp)
    k3h, k3p = rates(H + 0.5 * dt * k2h, P + 0.5 * dt * k2p, um, p, xp)
    k4h, k4p = rates(H + dt * k3h, P + dt * k3p, u1, p, xp)
    return (H + dt / 6.0 * (k1h + 2.0 * k2h + 2.0 * k3h + k4h),
            P + dt / 6.0 * (k1p + 2.0 * k2p + 2.0 * k3p + k4p))


def simulate(
    t: np.ndarray,
    Psp: np.ndarray,
    params: Parameters | None = None,
    x0: tuple | None = None,
    keep_every: int = 1,
    progress=None,
    engine: str = "auto",
) -> Trajectory:
    """Integrate the model driven by P_sp sampled on a uniform grid ``t``.

    Args:
        t: uniform time grid [s], shape (N,).
        Psp: set-point [mmHg], shape (N,) or (B, N) for a batch of B recordings.
        params: model parameters (nominal when omitted); an object whose attributes are
            arrays of shape (B,) gives each recording its own
            (:class:`baroinv.baroreflex.data.synthetic.StackedParameters`).
        x0: initial (H [s^-1], P [mmHg]), scalars or arrays of shape (B,). When omitted each
            recording starts at the equilibrium of its initial set-point.
        keep_every: return every k-th sample (the paper simulates at 5 ms and keeps 1 in 20).
        progress: optional callable receiving the fraction of the integration done since its
            last call (called about 100 times).
        engine: "casadi", "numpy", or "auto" (CasADi for fewer than :data:`CASADI_BELOW`
            recordings); the engines agree to rounding.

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
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    if not (isinstance(keep_every, int | np.integer) and keep_every >= 1):
        raise ValueError(f"keep_every must be a positive integer, got {keep_every!r}")

    if x0 is None:
        eq = np.array([equilibrium(u0, p) for u0 in U[:, 0]])
        H, P = eq[:, 0].copy(), eq[:, 1].copy()
    else:
        H = np.broadcast_to(np.asarray(x0[0], dtype=float), U.shape[:1]).copy()
        P = np.broadcast_to(np.asarray(x0[1], dtype=float), U.shape[:1]).copy()

    kept = np.arange(0, t.size, keep_every)
    if engine == "casadi" or (engine == "auto" and U.shape[0] < CASADI_BELOW):
        H_out, P_out = _integrate_casadi(U, H, P, dt, p, kept, progress)
    else:
        H_out, P_out = _integrate_numpy(U, H, P, dt, p, kept, progress)

    U_out = U[:, kept]
    if squeeze:
        return Trajectory(t[kept], H_out[0], P_out[0], U_out[0])
    return Trajectory(t[kept], H_out, P_out, U_out)


def _integrate_numpy(U, H, P, dt, p, kept, progress):
    """All recordings at once, one numpy RK4 step at a time; states at the ``kept`` indices."""
    n = U.shape[1] - 1
    H_out = np.empty((U.shape[0], kept.size))
    P_out = np.empty_like(H_out)
    H_out[:, 0], P_out[:, 0] = H, P
    j = 1
    report_every = max(1, n // 100)
    for k in range(n):
        H, P = rk4_step(H, P, U[:, k], U[:, k + 1], dt, p)
        if j < kept.size and k + 1 == kept[j]:
            H_out[:, j], P_out[:, j] = H, P
            j += 1
        if progress is not None and (k + 1) % report_every == 0:
            progress(report_every / n)
    return H_out, P_out


def _integrate_casadi(U, H, P, dt, p, kept, progress):
    """One recording at a time through the accumulated CasADi chunk; states at ``kept``."""
    B, n = U.shape[0], U.shape[1] - 1
    values = np.stack([np.broadcast_to(np.asarray(getattr(p, name), dtype=float), (B,))
                       for name in _RATE_PARAMS], axis=1)
    full, rest = divmod(n, CHUNK_STEPS)
    pieces = max(1, min(full, 100 // B)) if progress is not None else 1
    bounds = np.linspace(0, full, pieces + 1).round().astype(int)
    H_out = np.empty((B, kept.size))
    P_out = np.empty_like(H_out)
    for b in range(B):
        u, x = U[b], np.array([H[b], P[b]])
        states = [x[:, None]]
        for c0, c1 in zip(bounds[:-1], bounds[1:], strict=True):
            if c1 > c0:
                windows = np.lib.stride_tricks.sliding_window_view(
                    u[c0 * CHUNK_STEPS:c1 * CHUNK_STEPS + 1], CHUNK_STEPS + 1)[::CHUNK_STEPS]
                ends, X = _accumulated(c1 - c0)(x, windows.T, dt, values[b])
                x = np.asarray(ends)[:, -1]
                states.append(np.asarray(X))
            if progress is not None:
                progress((c1 - c0) * CHUNK_STEPS / (n * B))
        if rest:
            _, X = _chunk(rest)(x, u[full * CHUNK_STEPS:], dt, values[b])
            states.append(np.asarray(X))
            if progress is not None:
                progress(rest / (n * B))
        X = np.concatenate(states, axis=1)
        H_out[b], P_out[b] = X[0, kept], X[1, kept]
    return H_out, P_out


@lru_cache(maxsize=CHUNK_STEPS)
def _chunk(steps: int):
    """CasADi Function (x [H, P], u [steps + 1 set-points], dt, parameters) -> (x at the
    end, the states after each step as a 2 x steps matrix)."""
    import casadi as ca

    x, u = ca.SX.sym("x", 2), ca.SX.sym("u", steps + 1)
    dt, values = ca.SX.sym("dt"), ca.SX.sym("p", len(_RATE_PARAMS))
    p = SimpleNamespace(**{name: values[i] for i, name in enumerate(_RATE_PARAMS)})
    H, P, Hs, Ps = x[0], x[1], [], []
    for k in range(steps):
        H, P = rk4_step(H, P, u[k], u[k + 1], dt, p, xp=ca)
        Hs.append(H)
        Ps.append(P)
    return ca.Function(f"rk4_{steps}", [x, u, dt, values],
                       [ca.vertcat(H, P), ca.vertcat(ca.horzcat(*Hs), ca.horzcat(*Ps))])


@lru_cache(maxsize=64)
def _accumulated(chunks: int):
    """``chunks`` full chunks in a row, the state carried from one to the next (its first
    output holds the state after each chunk, one column each)."""
    return _chunk(CHUNK_STEPS).mapaccum(f"rk4_run_{chunks}", chunks, 1)
