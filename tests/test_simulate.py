import math

import numpy as np
import pytest
from baroinv.baroreflex.data.synthetic import (
    StackedParameters,
    SyntheticConfig,
    draw_envelope,
    envelope,
)
from baroinv.baroreflex.model.equations import equilibrium, rates
from baroinv.baroreflex.model.simulate import simulate
from scipy.integrate import solve_ivp


def _reference(t, u, params, t_eval):
    x0 = equilibrium(u[0], params)

    def f(tt, x):  # python floats and math.exp: the reference's 20 000 steps stay cheap
        dH, dP = rates(float(x[0]), float(x[1]), float(np.interp(tt, t, u)), params, xp=math)
        return [dH, dP]

    return solve_ivp(f, (t[0], t[-1]), x0, method="DOP853", rtol=1e-12, atol=1e-12,
                     t_eval=t_eval, max_step=t[1] - t[0])


def test_rk4_matches_tight_solve_ivp(params):
    desc = draw_envelope(np.random.default_rng(3), SyntheticConfig(duration_s=60))
    t = np.arange(0.0, 60.0 + 1e-9, 0.005)  # 12 000 steps; the reference's cost is per step
    u = envelope(t, desc)
    traj = simulate(t, u, params, keep_every=20)
    ref = _reference(t, u, params, traj.t)
    err_H = np.max(np.abs(ref.y[0] - traj.H) / ref.y[0])
    err_P = np.max(np.abs(ref.y[1] - traj.P) / ref.y[1])
    print(f"max relative error vs DOP853(rtol 1e-12): H {err_H:.2e}, P {err_P:.2e}")
    assert err_H < 1e-9 and err_P < 1e-9


def test_rk4_converges_with_order_four(params):
    """Halving the step divides the error by ~16 (input linear between the coarse samples)."""
    T = 40.0
    t_ref = np.arange(0.0, T + 1e-9, 0.0025)
    errors = []
    for dt in (0.4, 0.2, 0.1):
        t = np.arange(0.0, T + 1e-9, dt)
        # a smooth analytic input: the midpoint interpolation error is O(dt^2), so compare
        # against the reference driven by the same piecewise-linear input
        u = 95.0 + 20.0 * np.sin(2 * np.pi * t / 10.0)
        fine = simulate(t_ref, np.interp(t_ref, t, u), params)
        coarse = simulate(t, u, params)
        errors.append(np.max(np.abs(coarse.H - fine.H[:: round(dt / 0.0025)])))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    print("RK4 errors", errors, "observed orders", orders)
    assert np.all(orders > 3.5) and np.all(orders < 4.5)
    assert errors[-1] < 1e-6 * float(np.mean(coarse.H))


def test_batch_equals_single(params):
    t = np.arange(0.0, 20.0 + 1e-9, 0.01)
    U = np.stack([90 + 10 * np.sin(t / 3), 100 + 5 * np.cos(t / 2)])
    batch = simulate(t, U, params)
    single = simulate(t, U[1], params)
    np.testing.assert_array_equal(batch.H[1], single.H)
    np.testing.assert_array_equal(batch.P[1], single.P)


def test_constant_input_stays_at_equilibrium(params):
    t = np.arange(0.0, 30.0, 0.05)
    traj = simulate(t, np.full(t.size, 110.0), params)
    H, P = equilibrium(110.0, params)
    assert np.max(np.abs(traj.H - H)) < 1e-10 and np.max(np.abs(traj.P - P)) < 1e-8


def test_casadi_and_numpy_engines_agree_to_rounding(params):
    """The two engines run the same RK4 step; per-recording parameters and a grid that is no
    whole number of CasADi chunks (1001 steps) included."""
    t = np.arange(0.0, 10.01 + 1e-9, 0.01)
    U = np.stack([90 + 10 * np.sin(t / 3), 100 + 5 * np.cos(t / 2), 120 - 0.5 * t])
    stacked = StackedParameters([params, params.with_(alpha_sp=0.09), params.with_(C_a=1.2)])
    x0 = (np.full(3, 1.6), np.array([90.0, 100.0, 110.0]))
    fractions = []
    fast = simulate(t, U, stacked, x0, keep_every=7, engine="casadi", progress=fractions.append)
    slow = simulate(t, U, stacked, x0, keep_every=7, engine="numpy")
    assert fast.H.shape == slow.H.shape == (3, t[::7].size)
    np.testing.assert_allclose(fast.H, slow.H, rtol=1e-13, atol=0)
    np.testing.assert_allclose(fast.P, slow.P, rtol=1e-13, atol=0)
    assert len(fractions) > 3 and abs(sum(fractions) - 1.0) < 1e-12
    assert np.ptp(fast.P[:, -1]) > 1.0  # the recordings differ: each got its own parameters


def test_simulate_rejects_an_unknown_engine_and_a_bad_keep_every(params):
    t = np.arange(0.0, 1.0, 0.01)
    with pytest.raises(ValueError, match="engine"):
        simulate(t, np.full(t.size, 100.0), params, engine="fortran")
    with pytest.raises(ValueError, match="keep_every"):
        simulate(t, np.full(t.size, 100.0), params, keep_every=0)
