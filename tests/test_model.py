import casadi as ca
import numpy as np
import pytest
import torch
from baroinv.baroreflex.model import equations as model
from baroinv.baroreflex.model.parameters import Parameters


def random_states(n=200, seed=0):
    rng = np.random.default_rng(seed)
    return rng.uniform(0.9, 2.2, n), rng.uniform(40, 160, n), rng.uniform(50, 160, n)


def test_numpy_casadi_torch_agree_to_1e10(params):
    H, P, Psp = random_states()
    dH, dP = model.rates(H, P, Psp, params)
    f = model.casadi_rates(params)
    cH, cP = f(H, P, Psp)
    tH, tP = model.rates(*(torch.tensor(x, dtype=torch.float64) for x in (H, P, Psp)),
                         params, xp=torch)
    for ref, other in ((dH, np.asarray(cH).ravel()), (dP, np.asarray(cP).ravel()),
                       (dH, tH.numpy()), (dP, tP.numpy())):
        np.testing.assert_allclose(other, ref, rtol=1e-10, atol=1e-12)


def test_casadi_jacobian_matches_finite_differences(params):
    H, P, Psp = ca.SX.sym("H"), ca.SX.sym("P"), ca.SX.sym("Psp")
    x = ca.vertcat(H, P, Psp)
    dH, dP = model.rates(H, P, Psp, params, xp=ca)
    jac = ca.Function("J", [x], [ca.jacobian(ca.vertcat(dH, dP), x)])
    x0 = np.array([1.6, 90.0, 95.0])
    J = np.asarray(jac(x0))
    h = 1e-6 * np.maximum(1.0, np.abs(x0))
    for k in range(3):
        e = np.zeros(3)
        e[k] = h[k]
        up = np.array(model.rates(*(x0 + e), params))
        down = np.array(model.rates(*(x0 - e), params))
        fd = (up - down) / (2 * h[k])
        np.testing.assert_allclose(J[:, k], fd, rtol=1e-6, atol=1e-9)


@pytest.mark.parametrize("Psp", [60.0, 80.0, 100.0, 120.0, 140.0])
def test_equilibrium_is_a_fixed_point(params, Psp):
    H, P = model.equilibrium(Psp, params)
    dH, dP = model.rates(H, P, Psp, params)
    assert abs(dH) < 1e-12 and abs(dP) < 1e-9


def test_equilibria_span_the_documented_physiological_range(params):
    lo = model.equilibrium(60.0, params)
    hi = model.equilibrium(140.0, params)
    # DESIGN.md: MAP 65-120 mmHg and HR 86-116 bpm for P_sp 60-140 mmHg
    assert 85 < lo[0] * 60 < 87 and 115 < hi[0] * 60 < 117
    assert 64 < lo[1] < 67 and 118 < hi[1] < 121


def test_reachable_band_nominal(params):
    lo, hi = params.reachable_band_bpm()
    assert lo == pytest.approx(58.70588, abs=1e-4) and hi == pytest.approx(129.64706, abs=1e-4)


def test_parameters_reject_nonsense():
    with pytest.raises(ValueError, match="R_a"):
        Parameters(R_a=-1.0)
    with pytest.raises(ValueError, match="unknown"):
        Parameters.from_dict({"Ra": 1.0})
    assert Parameters(H0_bpm=90.0).H0 == pytest.approx(1.5)
