import re

import numpy as np
import pytest
from baroinv.baroreflex.config import override
from baroinv.baroreflex.data.recording import Recording
from baroinv.baroreflex.data.synthetic import SyntheticConfig, generate
from baroinv.baroreflex.estimators.algebraic import estimate as algebraic
from baroinv.baroreflex.estimators.result import STATUS_FAILED, Flag
from baroinv.baroreflex.model.left_inverse import Margins
from baroinv.inverse_ocp import transcription
from baroinv.inverse_ocp.problem import OCPConfig
from baroinv.inverse_ocp.solve import estimate
from baroinv.inverse_ocp.transcription import radau_matrices
from baroinv.inverse_ocp.windows import blend_weights, window_plan


@pytest.fixture(scope="module")
def noisy_300s():
    return list(generate(3, seed=21, config=SyntheticConfig(duration_s=300, fs_hz=5,
                                                            noise_bpm=1.0)))


@pytest.mark.parametrize("degree", [1, 2, 3])
def test_radau_differentiation_matrix_is_exact_on_polynomials(degree):
    tau, C = radau_matrices(degree)
    nodes = np.r_[0.0, tau]
    for k in range(degree + 1):
        values = nodes**k
        slope = C.T @ values
        np.testing.assert_allclose(slope, k * tau ** max(k - 1, 0) if k else 0 * tau,
                                   atol=1e-12)
    assert tau[-1] == pytest.approx(1.0)


def test_noise_free_data_are_recovered(params):
    rec = next(generate(1, seed=22, config=SyntheticConfig(duration_s=200, fs_hz=10)))
    est = estimate(rec, params, override(OCPConfig(), lam=0.01))
    assert est.ok, est.message
    m = est.metrics
    print({k: round(v["nrmse"], 5) for k, v in m.items()})
    assert m["P"]["smape"] < 1e-3 and m["Psp"]["smape"] < 1e-3


@pytest.mark.slow
def test_at_least_as_accurate_as_the_algebraic_inverse(params, noisy_300s):
    """Mean over recordings, on every variable and both metrics (the issue's criterion)."""
    ocp_runs = [estimate(rec, params) for rec in noisy_300s]
    alg_runs = [algebraic(rec, params) for rec in noisy_300s]
    assert all(o.ok for o in ocp_runs), [o.message for o in ocp_runs]
    for v in ("P", "Psp"):
        for m in ("smape", "nrmse"):
            o = np.mean([e.metrics[v][m] for e in ocp_runs])
            a = np.mean([e.metrics[v][m] for e in alg_runs])
            print(v, m, round(o, 5), round(a, 5))
            assert o <= a


def test_hard_constraints_hold_on_the_solution(params, noisy_300s):
    s_data = algebraic(noisy_300s[0], params).s
    eps = 0.95 * min(s_data.min(), 1 - s_data.max())  # tight, but the data satisfy it
    cfg = override(OCPConfig(), margins=Margins(eps_sat=eps, eps_deg=2.0))
    est = estimate(noisy_300s[0], params, cfg)
    assert est.ok, est.message
    # IPOPT relaxes bounds by 1e-8 (bound_relax_factor) in q = (P - P_sp)/100; in s that is
    # 1e-8 * 100 alpha_sp s (1 - s) <= 1.1e-8 at this s
    assert est.s.min() >= eps - 2e-8 and est.s.max() <= 1 - eps + 2e-8
    assert np.all(est.D >= 2.0 - 1e-8)
    assert est.P.min() >= 60.0 - 1e-6
    assert np.all(est.Y >= -params.V_H - 1e-9) and np.all(est.Y <= params.beta_H + 1e-9)
    # the dynamics are hard: the trapezoidal defects vanish on the returned nodes
    from baroinv.baroreflex.model.equations import rates

    dH, dP = rates(est.H / 60, est.P, est.Psp, params)
    dt = est.t[1] - est.t[0]
    defect = np.diff(est.H / 60) - dt / 2 * (dH[1:] + dH[:-1])
    assert np.max(np.abs(defect)) < 1e-8


def test_infeasible_dip_names_constraint_and_time_range(params):
    t = np.arange(0.0, 200.0, 0.2)
    H = 95.0 + np.random.default_rng(1).normal(0, 1, t.size)
    H[(t >= 120) & (t < 135)] = 45.0
    est = estimate(Recording(t, H, name="dip"), params)
    assert est.status == STATUS_FAILED
    found = re.search(r"H below the reachable band 58.7 bpm: -V_H <= Y cannot hold during "
                      r"([\d.]+)-([\d.]+) s", est.message)
    assert found, est.message
    start, stop = map(float, found.groups())
    assert 118 <= start <= 124 and 130 <= stop <= 137  # edges smoothed by the 12 s filter


def test_short_violation_is_an_artefact(params):
    t = np.arange(0.0, 200.0, 0.2)
    H = 95.0 + np.random.default_rng(2).normal(0, 0.5, t.size)
    H[(t >= 100) & (t < 101.6)] = 52.0  # 1.6 s
    est = estimate(Recording(t, H, name="blip"), params)
    assert est.ok, est.message
    blip = (t >= 100) & (t < 101.6)
    # the Hampel despike catches the whole blip: each of its samples flagged, none outside it
    assert np.all(est.flagged(Flag.DESPIKED)[blip]) and not est.flagged(Flag.DESPIKED)[~blip].any()
    assert est.extra["despiked_samples"] == blip.sum() and "despiked" in est.message
    assert np.all(np.isfinite(est.Psp)) and abs(np.median(est.H[blip]) - 95.0) < 2.0


def test_rest_heart_rate_with_P_min_is_reported_not_silently_fitted(params):
    """60-70 bpm needs P < 60 mmHg with nominal parameters: the tool must say so."""
    t = np.arange(0.0, 200.0, 0.2)
    H = 65.0 + 2 * np.sin(t / 10) + np.random.default_rng(3).normal(0, 1, t.size)
    est = estimate(Recording(t, H, name="rest"), params)
    assert est.status == STATUS_FAILED
    assert "P_lower_P_min" in est.message
    ok = estimate(Recording(t, H, name="rest"), params, override(OCPConfig(), P_min=None))
    assert ok.ok and ok.P.mean() < 60


def test_empty_A_stab_is_said(params, noisy_300s):
    cfg = override(OCPConfig(), margins=Margins(eps_sat=1e-3, eps_deg=3.0))
    est = estimate(noisy_300s[0], params, cfg)
    assert est.status == STATUS_FAILED and "A_stab is empty" in est.message


def test_nlp_is_built_once_per_size(params, noisy_300s):
    transcription._CACHE.clear()
    first = estimate(noisy_300s[0], params)
    second = estimate(noisy_300s[1], params)
    assert not first.extra["nlp_cached"] and second.extra["nlp_cached"]


def test_windowed_solve_matches_single_window(params, noisy_300s):
    """At the default 60 s overlap the seams cost a small fraction of the estimation error."""
    rec = noisy_300s[0]
    whole = estimate(rec, params)
    windowed = estimate(rec, params, override(OCPConfig(), window_samples=900, min_overlaps=3))
    assert windowed.extra["windows"] == 3 and windowed.extra["window_samples"] == 701
    assert windowed.extra["overlap_samples"] == 301  # 300 asked; the even spread gives 301
    diff = windowed.Psp - whole.Psp
    rms_error = np.sqrt(np.mean((whole.Psp - rec.Psp) ** 2))  # mmHg
    assert np.sqrt(np.mean(diff**2)) < 0.03 * rms_error
    assert np.max(np.abs(diff)) < 0.25 * rms_error
    jumps = np.abs(np.diff(windowed.Psp))
    assert jumps.max() < 1.05 * np.abs(np.diff(whole.Psp)).max()  # no seams


def test_window_overlap_is_a_time_and_windows_grow_with_the_rate():
    w = OCPConfig().windows
    assert w.samples(0.2) == (4000, 300)  # 5 Hz
    assert w.samples(0.1) == (6000, 600)  # 10 Hz: the largest window holds ten overlaps
    assert w.samples(0.25) == (4000, 240)
    for dt in (0.02, 0.1, 0.2, 1.0):
        window, overlap = w.samples(dt)
        plan = window_plan(100000, window, overlap)
        shared = [b0 - a1 for (_, b0), (a1, _) in zip(plan, plan[1:], strict=False)]
        assert min(shared) >= overlap and 2 * overlap < window


def test_windows_without_overlap_meet_and_blend_to_ones():
    w = override(OCPConfig(), overlap_s=0.0).windows
    assert w.samples(0.2) == (4000, 0)
    assert override(OCPConfig(), overlap_s=0.09).windows.samples(0.2)[1] == 0  # < half a sample
    plan = window_plan(12000, 4000, 0)
    assert plan == [(0, 4000), (4000, 8000), (8000, 12000)]  # they meet, sharing nothing
    for weights in blend_weights(plan, 12000):
        np.testing.assert_array_equal(weights, 1.0)
    plan = window_plan(10000, 4000, 0)  # the even spread shares one sample
    total = np.zeros(10000)
    for (a, b), weights in zip(plan, blend_weights(plan, 10000), strict=True):
        total[a:b] += weights
    np.testing.assert_allclose(total, 1.0)


def test_window_plan_and_blend_are_a_partition_of_unity():
    plan = window_plan(1050, 400, 100)
    assert plan == [(0, 338), (237, 575), (475, 813), (712, 1050)]  # overlaps 100-101
    for N, window, overlap in ((1050, 400, 100), (30000, 12000, 1000), (12001, 12000, 1000),
                               (200000, 12000, 1000), (23000, 12000, 1000)):
        other = window_plan(N, window, overlap)
        sizes = {b - a for a, b in other}
        assert len(sizes) == 1 and sizes.pop() <= window
        assert other[0][0] == 0 and other[-1][1] == N
        shared = [b0 - a1 for (_, b0), (a1, _) in zip(other, other[1:], strict=False)]
        assert min(shared) >= overlap and max(shared) <= overlap + 1
        fewer = len(other) - 1  # one window fewer cannot cover N
        assert fewer * (window - overlap) + overlap < N
    total = np.zeros(1050)
    for (a, b), w in zip(plan, blend_weights(plan, 1050), strict=True):
        total[a:b] += w
    np.testing.assert_allclose(total, 1.0)
    assert window_plan(300, 400, 100) == [(0, 300)]


def test_config_validation():
    with pytest.raises(ValueError):
        override(OCPConfig(), scheme="euler")
    with pytest.raises(ValueError):
        override(OCPConfig(), scheme="radau", degree=5)
    for bad in (dict(window_samples=10), dict(overlap_s=-1.0), dict(min_overlaps=2)):
        with pytest.raises(ValueError):
            override(OCPConfig(), **bad)


def test_optional_boundedness_constraints_hold(params, noisy_300s):
    """|ds/dt| <= M_sdot and |dY/dt| <= M_Ydot at the collocation points, when asked for."""
    free = estimate(noisy_300s[0], params)
    dt = free.t[1] - free.t[0]
    M = 0.5 * np.abs(np.diff(free.s) / dt).max()  # binds: half of what the free fit uses
    est = estimate(noisy_300s[0], params, override(OCPConfig(), M_sdot=M, M_Ydot=1.0))
    assert est.ok, est.message
    assert np.abs(np.diff(est.s) / dt).max() <= M * (1 + 1e-6)
    assert np.abs(np.diff(est.Y) / dt).max() <= 1.0 + 1e-6


@pytest.fixture(scope="module")
def short_window(params):
    """120 samples of a noisy recording and a trapezoidal "tv2+tv" NLP of that size."""
    from baroinv.inverse_ocp.problem import OCPProblem, SolverOptions, TranscriptionConfig
    from baroinv.inverse_ocp.transcription import Transcription

    rec = next(generate(1, seed=23, config=SyntheticConfig(duration_s=60, fs_hz=5,
                                                           noise_bpm=1.0)))
    N, dt = 120, 0.2
    H_m = rec.H[:N]
    nlps = {reg: Transcription(N, OCPProblem(regularizer=reg), TranscriptionConfig(),
                               SolverOptions(), params) for reg in ("tv2", "tv2+tv")}
    return nlps, H_m, dt


def _solve(nlp, H_m, dt, lam, lam_tv=0.0):
    N = H_m.size
    x0 = nlp.initial_guess(H_m, np.full(N, 95.0), np.full(N, 95.0), dt)
    sol = nlp.solve(H_m, np.ones(N), 1.0, lam, dt, x0, lam_tv=lam_tv)
    assert sol["success"], sol["return_status"]
    return sol


def test_tv2_plus_tv_objective_is_the_two_total_variations(short_window):
    """At the optimum the slacks are complementary: the regulariser's value is
    lam sum |d(dP_sp/dt)| + lam_tv sum |dP_sp| over the solution's own P_sp."""
    nlps, H_m, dt = short_window
    lam, lam_tv = 0.3, 0.2
    sol = _solve(nlps["tv2+tv"], H_m, dt, lam, lam_tv)
    Psp = sol["coll"]["Psp"]
    steps = np.diff(Psp)
    expected = lam * np.abs(np.diff(steps / dt)).sum() + lam_tv * np.abs(steps).sum()
    assert sol["objective_reg"] == pytest.approx(expected, rel=1e-3)


def test_tv_term_vanishes_continuously_into_tv2(short_window):
    """lam_tv -> 0 approaches the "tv2" solution, and a larger lam_tv flattens P_sp."""
    nlps, H_m, dt = short_window
    tv2 = _solve(nlps["tv2"], H_m, dt, 0.3)["Psp"]
    near = _solve(nlps["tv2+tv"], H_m, dt, 0.3, 1e-4)["Psp"]
    np.testing.assert_allclose(near, tv2, atol=0.05)  # mmHg
    variation = [np.abs(np.diff(_solve(nlps["tv2+tv"], H_m, dt, 0.3, tv)["Psp"])).sum()
                 for tv in (1e-4, 0.3, 3.0)]
    assert variation[0] > variation[1] > variation[2]


def test_zero_tv_weight_solves_the_tv2_problem(params, noisy_300s):
    """lam_tv = 0 is plain "tv2" (estimate switches NLP rather than leave slacks unpriced)."""
    rec = noisy_300s[0]
    zero = estimate(rec, params, override(OCPConfig(), lam=0.3, lam_tv=0.0))
    tv2 = estimate(rec, params, override(OCPConfig(), lam=0.3, regularizer="tv2"))
    assert zero.ok and tv2.ok
    assert zero.extra["regularizer"] == "tv2" and zero.extra["lam_tv"] == 0.0
    np.testing.assert_allclose(zero.Psp, tv2.Psp, atol=1e-9)
