import numpy as np
import pytest
from baroinv.baroreflex.model import stability as st
from baroinv.baroreflex.model.equations import pressure_decay_rate
from baroinv.comparisons.studies.stability_study import StudyConfig, derive_bounds, empirical_pairs


@pytest.fixture(scope="module")
def grid(params):
    return st.AStabGrid(params)


@pytest.mark.parametrize("eps_sat", [1e-3, 0.05, 0.3, 0.45])
def test_suprema_match_closed_forms(grid, params, eps_sat):
    assert st.Gamma(grid, eps_sat, 1e-3) == pytest.approx(1 + params.gamma * (1 - eps_sat),
                                                          abs=2e-3 * params.gamma)
    assert st.a_max(params, eps_sat) == pytest.approx(pressure_decay_rate(1 - eps_sat, params))
    L_a = params.alpha / (params.R_a * params.C_a * (1 + params.alpha * eps_sat) ** 2)
    assert st.L_a(params, eps_sat) == pytest.approx(L_a)
    frac2 = (1 - 2 * eps_sat) / (eps_sat * (1 - eps_sat)) ** 2
    assert st.L_frac2(eps_sat) == pytest.approx(frac2, rel=1e-9)
    assert st.L_log(eps_sat) == pytest.approx(1 / (eps_sat * (1 - eps_sat)))
    assert st.M_log(eps_sat) == pytest.approx(np.log((1 - eps_sat) / eps_sat))


def test_grad_A_against_finite_differences(params):
    s, Y, h = 0.4, 0.1, 1e-6
    dA_ds = (st.A_of(s + h, Y, params) - st.A_of(s - h, Y, params)) / (2 * h)
    dA_dY = (st.A_of(s, Y + h, params) - st.A_of(s, Y - h, params)) / (2 * h)
    assert st.grad_A_abs_sum(s, Y, params) == pytest.approx(abs(dA_ds) + abs(dA_dY), rel=1e-7)


def test_C_H_composition_and_paper_fact(grid, params):
    b = st.Bounds()
    t = st.terms(grid, 0.1, 1.0, b)
    expected = b.T * (t["L_a"] * b.U * t["K_sH"] + params.b
                      + (t["L_log"] * t["K_sdot"] + t["K_s"] * t["K_sH"]) / params.alpha_sp)
    assert t["C_H"] == pytest.approx(expected)
    assert t["|b|T"] == pytest.approx(258.06, abs=0.01)  # the fact: |b| T ~ 258
    assert np.log10(t["C_H"]) > 2.4


def test_C_H_linear_in_T_and_decreasing_in_margins(grid):
    c8 = st.stability_constant(grid, 0.1, 1.0, st.Bounds(T=8.0))
    c4 = st.stability_constant(grid, 0.1, 1.0, st.Bounds(T=4.0))
    assert c8 == pytest.approx(2 * c4)
    es = np.logspace(-3, np.log10(0.49), 8)
    ed = np.logspace(-3, 0.3, 8)
    C = st.sweep(grid, es, ed)
    assert np.all(np.diff(C, axis=0) < 0) and np.all(np.diff(C, axis=1) < 0)


def test_empty_A_stab_is_marked_not_valued(grid):
    hi = 2.646  # largest |D| on the nominal box
    assert not grid.is_empty(1e-3, hi - 0.01)
    assert grid.is_empty(1e-3, hi + 0.01)
    with pytest.raises(st.EmptyAStab):
        st.stability_constant(grid, 1e-3, 3.0)
    C = st.sweep(grid, [1e-3, 0.49], [1.0, 2.5, 3.0])
    assert np.isnan(C[0, 2]) and np.isnan(C[1, 1]) and np.isfinite(C[0, 1])


def test_bound_holds_on_trajectory_pairs(grid, params):
    rows = empirical_pairs(grid, StudyConfig(n_pairs=60, seed=5), params)
    assert len(rows) >= 55
    assert all(r["actual"] <= r["bound"] for r in rows)
    assert all(r["actual"] > 0 for r in rows)


@pytest.mark.slow
def test_default_bounds_cover_fresh_simulations(params):
    ref = derive_bounds(params, n=2)
    b = st.Bounds()
    assert ref["U"] <= b.U and ref["M_Ydot"] <= b.M_Ydot and ref["M_sdot"] <= b.M_sdot
