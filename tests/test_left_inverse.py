import casadi as ca
import numpy as np
import pytest
from baroinv.baroreflex.model import left_inverse as li
from baroinv.baroreflex.model.equations import baroreflex_activation, pressure_decay_rate, rates


def test_root_is_the_unique_admissible_one(params):
    Y = np.linspace(-params.V_H, params.beta_H, 101)
    s = li.admissible_root(Y, params)
    assert np.all((s >= 0) & (s <= 1))
    np.testing.assert_allclose(li.Q(s, Y, params), 0.0, atol=1e-14)
    A = params.V_H * params.gamma
    other = -(params.beta_H + params.V_H + params.gamma * Y) / A - s  # Vieta
    assert np.all((other < 0) | (other > 1))
    assert li.admissible_root(-params.V_H, params) == pytest.approx(1.0)
    assert li.admissible_root(params.beta_H, params) == pytest.approx(0.0, abs=1e-15)


def test_root_leaves_unit_interval_outside_admissible_Y(params):
    assert li.admissible_root(params.beta_H + 0.1, params) < 0
    assert li.admissible_root(-params.V_H - 0.1, params) > 1


def test_Y_of_s_inverts_the_root(params):
    s = np.linspace(0.0, 1.0, 51)
    np.testing.assert_allclose(li.admissible_root(li.Y_of_s(s, params), params), s,
                               atol=1e-13)


def test_D_is_dQ_ds_and_its_box_range(params):
    s, Y = 0.3, 0.1
    h = 1e-6
    fd = (li.Q(s + h, Y, params) - li.Q(s - h, Y, params)) / (2 * h)
    assert li.D(s, Y, params) == pytest.approx(fd, rel=1e-9)
    lo, hi = li.D_range(params)
    assert lo == pytest.approx(1.776) and hi == pytest.approx(2.646)  # DESIGN: [1.78, 2.65]


def _symbolic_io_residuals(params):
    """CasADi residuals of the paper's triangular I/O system, given (H, P, Psp, dPsp).

    The derivatives along trajectories are formed by the chain rule on the model, so the
    residuals vanish identically; evaluated on trajectories they must be round-off.
    """
    H, P, Psp, dPsp = (ca.SX.sym(n) for n in ("H", "P", "Psp", "dPsp"))
    dH, dP = rates(H, P, Psp, params, xp=ca)
    x = ca.vertcat(H, P, Psp)
    xdot = ca.vertcat(dH, dP, dPsp)
    ddH = ca.jtimes(dH, x, xdot)
    s = baroreflex_activation(P, Psp, params, xp=ca)
    sdot = ca.jtimes(s, x, xdot)
    Y = li.Y_of(H, dH, params)
    Ydot = ddH + params.delta_H * dH
    a = pressure_decay_rate(s, params)
    r_psp = (dPsp + a * Psp + (sdot / (s * (1 - s)) + a * ca.log(s / (1 - s))) / params.alpha_sp
             - params.b * H)
    r_q = li.Q(s, Y, params)
    r_sdot = sdot + (params.gamma * s + 1) / li.D(s, Y, params) * Ydot
    return ca.Function("io", [H, P, Psp, dPsp], [r_psp, r_q, r_sdot])


def test_triangular_io_relation_holds_on_trajectories(params, fine_trajectory):
    tr = fine_trajectory
    dPsp = np.gradient(tr.Psp, tr.t)  # any value works: the identity holds for every dPsp
    r_psp, r_q, r_sdot = (np.asarray(r).ravel() for r in
                          _symbolic_io_residuals(params)(tr.H, tr.P, tr.Psp, dPsp))
    print("max |residual|: Psp eq", np.abs(r_psp).max(), "Q", np.abs(r_q).max(),
          "sdot", np.abs(r_sdot).max())
    assert np.abs(r_psp).max() < 1e-10
    assert np.abs(r_q).max() < 1e-13
    assert np.abs(r_sdot).max() < 1e-13


def test_s_dot_formula_matches_finite_differences_on_trajectory(params, fine_trajectory):
    tr = fine_trajectory
    dH, _ = rates(tr.H, tr.P, tr.Psp, params)
    Y = li.Y_of(tr.H, dH, params)
    s = li.admissible_root(Y, params)
    np.testing.assert_allclose(s, baroreflex_activation(tr.P, tr.Psp, params), atol=1e-12)
    Ydot = np.gradient(Y, tr.t)
    sdot_fd = np.gradient(s, tr.t)
    sdot = li.s_dot(s, Y, Ydot, params)
    assert np.max(np.abs(sdot - sdot_fd)[5:-5]) < 1e-6


def test_admissibility_report_counts_violations(params):
    t = np.arange(0.0, 100.0, 0.2)
    H = np.full(t.size, 1.5)
    H[100:150] = 0.9  # 54 bpm: below the reachable band for 10 s
    rep = li.admissibility_report(t, H, np.zeros_like(H), params)
    assert rep.frac_Y_below == pytest.approx(50 / t.size)
    assert rep.frac_H_below_band == pytest.approx(50 / t.size)
    assert rep.longest_violation_s == pytest.approx(10.0)
    assert rep.longest_violation_start_s == pytest.approx(20.0)
    assert rep.frac_in_CLI == pytest.approx(1 - 50 / t.size)
    assert "longest violation" in rep.summary()


def test_runs_and_longest_run():
    mask = np.array([0, 1, 1, 0, 1, 1, 1, 0, 1], bool)
    assert li.runs(mask) == [(1, 3), (4, 7), (8, 9)]
    assert li.longest_run(mask) == (4, 3)
    assert li.longest_run(np.zeros(4, bool)) == (0, 0)


def test_margins_validate():
    with pytest.raises(ValueError):
        li.Margins(eps_sat=0.5)
