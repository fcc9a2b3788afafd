"""Credible bands of the OCP: the Laplace precision against finite differences, the banded
selected inverse against the dense reduced covariance, ordering and coverage."""

import numpy as np
import pytest
from baroinv.baroreflex.config import override
from baroinv.baroreflex.data.synthetic import SyntheticConfig, generate
from baroinv.baroreflex.estimators.bands import coverage
from baroinv.baroreflex.estimators.result import BAND_COLUMNS
from baroinv.baroreflex.run.estimate_files import read_estimate, save_estimate
from baroinv.inverse_ocp.problem import OCPConfig, OCPProblem, SolverOptions, TranscriptionConfig
from baroinv.inverse_ocp.solve import estimate
from baroinv.inverse_ocp.transcription import SCALE_P, Transcription
from baroinv.inverse_ocp.uncertainty import (
    band_inverse,
    node_marginals,
    precision_parts,
    reduced_covariance_dense,
)


@pytest.fixture(scope="module")
def tiny(params):
    """A solved 24-sample problem with the smooth (quadratic) regulariser."""
    rec = next(generate(1, seed=5, config=SyntheticConfig(duration_s=60, fs_hz=5,
                                                          noise_bpm=1.0)))
    N, dt, sigma, lam = 24, 0.2, 1.0, 0.05
    H_m = rec.H[100:100 + N]
    nlp = Transcription(N, OCPProblem(regularizer="quadratic"), TranscriptionConfig(),
                        SolverOptions(), params)
    x0 = nlp.initial_guess(H_m, np.full(N, 95.0), np.full(N, 95.0), dt)
    weights = np.ones(N)
    sol = nlp.solve(H_m, weights, sigma, lam, dt, x0)
    assert sol["success"], sol["return_status"]
    return nlp, sol, H_m, weights, sigma, lam, dt


def _lagrangian_hessian_fd(nlp, sol, H_m, weights, sigma, lam, dt, step=1e-4):
    """Hessian of (f + lam_g^T g) / dt over the node variables (h_k, p_k, q_k), by central
    second differences of the NLP's own objective and constraint rows."""
    N = nlp.N
    par = nlp.parameters(H_m, weights, sigma, lam, dt)
    mu = sol["lam_g"]

    def lagrangian(x):
        f, g = nlp.objective_and_constraints(x, par)
        return (float(f) + float(mu @ np.asarray(g).ravel())) / dt

    # node ordering 3k + c  <->  block ordering c N + k (blocks h, p, q)
    order = np.array([c * N + k for k in range(N) for c in range(3)])
    x0 = sol["x"].copy()
    n = 3 * N
    Hs = np.zeros((n, n))
    for i in range(n):
        for j in range(i, n):
            e_i, e_j = np.zeros_like(x0), np.zeros_like(x0)
            e_i[order[i]] = step
            e_j[order[j]] = step
            Hs[i, j] = (lagrangian(x0 + e_i + e_j) - lagrangian(x0 + e_i - e_j)
                        - lagrangian(x0 - e_i + e_j) + lagrangian(x0 - e_i - e_j)) / (4 * step**2)
            Hs[j, i] = Hs[i, j]
    return Hs


def test_laplace_precision_matches_finite_difference_hessian(tiny):
    nlp, sol, H_m, w, sigma, lam, dt = tiny
    W, A, active = precision_parts(nlp, sol, H_m, w, sigma, lam, dt, tv_smoothing=1.0)
    fd = _lagrangian_hessian_fd(*tiny)
    scale = np.abs(fd).max()
    np.testing.assert_allclose(W.toarray(), fd, atol=1e-5 * scale)
    # and the constraint Jacobian against finite differences of the dynamics rows
    par = nlp.parameters(H_m, w, sigma, lam, dt)
    N = nlp.N
    order = np.array([c * N + k for k in range(N) for c in range(3)])
    J = np.zeros((2 * (N - 1), 3 * N))
    for i in range(3 * N):
        e = np.zeros_like(sol["x"])
        e[order[i]] = 1e-6
        g_plus = np.asarray(nlp.objective_and_constraints(sol["x"] + e, par)[1]).ravel()
        g_minus = np.asarray(nlp.objective_and_constraints(sol["x"] - e, par)[1]).ravel()
        J[:, i] = (g_plus - g_minus)[: 2 * (N - 1)] / 2e-6
    np.testing.assert_allclose(A.toarray(), J, atol=1e-7)


def test_banded_selected_inverse_matches_dense_reduced_covariance(tiny):
    nlp, sol, H_m, w, sigma, lam, dt = tiny
    W, A, active = precision_parts(nlp, sol, H_m, w, sigma, lam, dt, tv_smoothing=1.0)
    sd_P, sd_Psp = node_marginals(W, A, active)
    S = reduced_covariance_dense(W, A, active)
    p, q = np.arange(nlp.N) * 3 + 1, np.arange(nlp.N) * 3 + 2
    dense_P = SCALE_P * np.sqrt(S[p, p])
    dense_Psp = SCALE_P * np.sqrt(S[p, p] + S[q, q] - 2 * S[p, q])
    np.testing.assert_allclose(sd_P, dense_P, rtol=1e-4)
    np.testing.assert_allclose(sd_Psp, dense_Psp, rtol=1e-4)


@pytest.mark.parametrize("n, u, block", [(40, 3, 1), (40, 3, 3), (41, 8, 3), (30, 5, 2)])
def test_takahashi_recursion_is_the_inverse_inside_the_band(n, u, block):
    rng = np.random.default_rng(0)
    M = np.zeros((n, n))
    for d in range(u + 1):
        v = rng.normal(size=n - d)
        M += np.diag(v, d) + (np.diag(v, -d) if d else 0)
    M += np.eye(n) * (np.abs(M).sum(1).max() + 1)  # diagonally dominant: SPD
    ab = np.zeros((u + 1, n))
    for d in range(u + 1):
        ab[u - d, d:] = np.diag(M, d)
    var, cov1 = band_inverse(ab, block)
    inv = np.linalg.inv(M)
    np.testing.assert_allclose(var, np.diag(inv), rtol=1e-10)
    np.testing.assert_allclose(cov1[:-1], np.diag(inv, 1), rtol=1e-10)


@pytest.fixture(scope="module")
def slow_estimates(params):
    recs = list(generate(3, seed=31, config=SyntheticConfig(duration_s=300, fs_hz=5,
                                                            noise_bpm=1.0)))
    return recs, [estimate(r, params) for r in recs]


def test_band_orders_lo_estimate_hi_and_round_trips(slow_estimates, tmp_path):
    _, ests = slow_estimates
    for est in ests:
        assert est.ok, est.message
        b = est.bands
        assert set(b) == set(BAND_COLUMNS)
        assert np.all(b["P_lo"] <= est.P) and np.all(est.P <= b["P_hi"])
        assert np.all(b["Psp_lo"] <= est.Psp) and np.all(est.Psp <= b["Psp_hi"])
        assert np.all(b["Psp_hi"] - b["Psp_lo"] > 0)
        assert est.extra["band"]["level"] == 0.9
    save_estimate(ests[0], tmp_path, "r")
    back = read_estimate(tmp_path, "r")
    np.testing.assert_allclose(back.bands["Psp_lo"], ests[0].bands["Psp_lo"], rtol=1e-9)
    assert back.extra["band"]["method"] == "laplace"


def test_coverage_on_a_small_seeded_set(slow_estimates):
    """Pooled coverage of the 90 % P_sp band on three 300 s slow recordings (seed 31)."""
    recs, ests = slow_estimates
    cov = [coverage(e.t, np.interp(e.t, r.t, r.Psp), e.bands["Psp_lo"], e.bands["Psp_hi"],
                    e.flags) for r, e in zip(recs, ests, strict=True)]
    print("P_sp coverage", np.round(cov, 3))
    assert 0.8 <= np.mean(cov) <= 0.98
    assert all(e.extra["band"]["Psp_coverage"] == pytest.approx(c)
               for e, c in zip(ests, cov, strict=True))


def test_band_zero_turns_bands_off(params, slow_estimates):
    recs, _ = slow_estimates
    est = estimate(recs[0], params, override(OCPConfig(), level=0.0))
    assert est.ok and not est.bands and "band" not in est.extra


def test_H0_and_DeltaV_sensitivities_match_finite_differences(params):
    """The linearised level sensitivities against re-estimating with perturbed H0, DeltaV
    (algebraic inverse of noise-free data: the map the calibration moves along)."""
    from baroinv.baroreflex.estimators.algebraic import estimate as algebraic
    from baroinv.baroreflex.estimators.bands import level_sensitivities

    rec = next(generate(1, seed=8, config=SyntheticConfig(duration_s=200, fs_hz=5)))
    base = algebraic(rec, params)
    dP_H0, dPsp_H0, dP_DV, dPsp_DV = level_sensitivities(base, params)
    inner = slice(200, -50)
    for name, delta, g_P, g_Psp in (("H0_bpm", 0.5, dP_H0, dPsp_H0),
                                    ("DeltaV", 0.5, dP_DV, dPsp_DV)):
        up = algebraic(rec, params.with_(**{name: getattr(params, name) + delta}))
        down = algebraic(rec, params.with_(**{name: getattr(params, name) - delta}))
        fd_P = (up.P - down.P) / (2 * delta)
        fd_Psp = (up.Psp - down.Psp) / (2 * delta)
        np.testing.assert_allclose(g_P[inner], fd_P[inner], atol=0.05 * np.abs(fd_P).max())
        np.testing.assert_allclose(g_Psp[inner], fd_Psp[inner],
                                   atol=0.05 * np.abs(fd_Psp).max())


def test_calibration_covariance_counts_correlated_residuals_once():
    from baroinv.baroreflex.run.calibration import fit_covariance

    rng = np.random.default_rng(1)
    n = 400
    J = np.column_stack([np.ones(n), np.linspace(0, 1, n)])
    white = rng.normal(size=n)
    cov = fit_covariance(J, white, fixed_H0=False)
    naive = np.sum(white**2) / (n - 2) * np.linalg.inv(J.T @ J)
    np.testing.assert_allclose(cov, naive, rtol=0.15)
    red = np.convolve(rng.normal(size=n + 50), np.ones(50) / 50, "valid")[:n]
    red *= np.std(white) / np.std(red)
    assert fit_covariance(J, red, fixed_H0=False)[0, 0] > 10 * naive[0, 0]
    assert fit_covariance(J[:, 1:], white, fixed_H0=True)[0, 0] == 0.0


def test_gap_segments_join_their_bands(params):
    from baroinv.baroreflex.data.recording import Recording
    from baroinv.baroreflex.run.segments import estimate_in_segments

    rec = next(iter(generate(1, seed=3, config=SyntheticConfig(duration_s=400, fs_hz=5,
                                                               noise_bpm=1.0))))
    keep = (rec.t < 150) | (rec.t >= 250)
    holed = Recording(rec.t[keep], rec.H[keep], rec.P[keep], rec.Psp[keep], "holed")
    est = estimate_in_segments(estimate, holed, params=params, config=OCPConfig())
    assert est.ok and len(est.extra["segments"]) == 2
    assert all(est.bands[c].shape == est.t.shape for c in BAND_COLUMNS)
    assert np.all(est.bands["Psp_lo"] <= est.Psp) and np.all(est.Psp <= est.bands["Psp_hi"])
    band = est.extra["band"]
    assert band["method"] == "laplace" and 0.0 <= band["Psp_coverage"] <= 1.0
    assert band["Psp_coverage"] == pytest.approx(coverage(
        est.t, np.interp(est.t, holed.t, holed.Psp), est.bands["Psp_lo"],
        est.bands["Psp_hi"], est.flags))


def test_compare_tabulates_band_coverage_and_width(slow_estimates, tmp_path):
    from baroinv.comparisons.studies.benchmark import compare

    recs, _ = slow_estimates
    res = compare(recs[:1], tmp_path, methods=("ocp",), jobs=0, progress=False,
                  oracle=False, band=0.8)
    row = next(r for r in res["rows"] if r["method"] == "ocp")
    assert row["band_level"] == 0.8 and 0.0 <= row["band_Psp_coverage"] <= 1.0
    report = (tmp_path / "report.md").read_text()
    assert "## Credible bands" in report and "| ocp | all | 1 | 0.8 |" in report
