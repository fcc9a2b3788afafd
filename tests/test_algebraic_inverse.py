import numpy as np
import pytest
from baroinv.baroreflex.data.recording import Recording
from baroinv.baroreflex.data.synthetic import SyntheticConfig, generate
from baroinv.baroreflex.estimators.algebraic import (
    AlgebraicConfig,
    estimate,
    integrate_pressure,
    invert,
)
from baroinv.baroreflex.estimators.result import (
    FLAG_OUTSIDE_A_STAB,
    FLAG_OUTSIDE_CLI,
    STATUS_FLAGGED,
)
from baroinv.baroreflex.model.equations import baroreflex_activation, rates
from baroinv.baroreflex.model.left_inverse import Margins


def test_exact_derivatives_recover_P_and_Psp(params, fine_trajectory):
    """Noise-free 10 Hz samples with exact dH/dt: max relative error <= 1e-4."""
    tr = fine_trajectory
    k = slice(None, None, 20)
    t, H, P, Psp = tr.t[k], tr.H[k], tr.P[k], tr.Psp[k]
    dH, _ = rates(H, P, Psp, params)
    r = invert(t, H, dH, params, Margins())
    err_P = np.max(np.abs(r["P"] - P) / P)
    err_u = np.max(np.abs(r["Psp"] - Psp) / Psp)
    print(f"max relative error P {err_P:.2e}, Psp {err_u:.2e}")
    assert err_P <= 1e-4 and err_u <= 1e-4
    np.testing.assert_allclose(r["s"], baroreflex_activation(P, Psp, params), atol=1e-12)


def test_pressure_integration_is_second_order(params, fine_trajectory):
    tr = fine_trajectory
    s = baroreflex_activation(tr.P, tr.Psp, params)
    errors = []
    for k in (40, 20, 10):
        P = integrate_pressure(tr.t[::k], s[::k], tr.H[::k], params, P0=tr.P[0])
        errors.append(np.max(np.abs(P - tr.P[::k])))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(orders > 1.8), orders


def test_sampled_noise_free_10hz_smape_below_0p002(params):
    recs = list(generate(3, seed=11, config=SyntheticConfig(duration_s=300.0, fs_hz=10.0)))
    for rec in recs:
        m = estimate(rec, params).metrics
        print(rec.name, {k: round(v["smape"], 5) for k, v in m.items()})
        assert m["P"]["smape"] <= 0.002 and m["Psp"]["smape"] <= 0.002


@pytest.mark.slow
def test_noisy_5hz_accuracy_targets(params, noisy_5hz):
    """4 recordings, 600 s at 5 Hz, 1 bpm noise: SMAPE <= 0.006, NRMSE <= 0.03 (means).

    The same thresholds as on the issue's 12 (``comparisons/bench/algebraic.py``), whose
    worst single recording meets them too (P and Psp SMAPE <= 0.005, NRMSE <= 0.02), so the
    mean of the first 4 is no easier a target than the mean of 12."""
    scores = [estimate(r, params).metrics for r in noisy_5hz]
    means = {(v, m): np.mean([s[v][m] for s in scores]) for v in ("P", "Psp")
             for m in ("smape", "nrmse", "constant_smape", "constant_nrmse")}
    print({f"{v} {m}": round(x, 4) for (v, m), x in means.items()})
    for v in ("P", "Psp"):
        assert means[v, "smape"] <= 0.006 and means[v, "nrmse"] <= 0.03
        assert means[v, "nrmse"] < 0.2 * means[v, "constant_nrmse"]


def test_samples_outside_CLI_are_flagged_not_silently_clipped(params):
    t = np.arange(0.0, 120.0, 0.2)
    H = np.full(t.size, 80.0)
    H[300:360] = 52.0  # below the reachable band for 12 s
    est = estimate(Recording(t, H, name="dip"), params)
    assert est.status == STATUS_FLAGGED and "outside A_stab" in est.message
    inside_dip = est.flags[310:350]
    assert np.all(inside_dip & FLAG_OUTSIDE_CLI) and np.all(inside_dip & FLAG_OUTSIDE_A_STAB)
    assert est.admissibility["frac_Y_below"] > 0.05
    assert np.all(np.isfinite(est.Psp))


def test_estimate_reports_timing_and_config(params, noisy_5hz):
    est = estimate(noisy_5hz[0], params, AlgebraicConfig())
    assert est.method == "algebraic" and est.seconds > 0
    assert est.config["preprocess"]["savgol_window_s"] == 12.0
    assert set(est.metrics) == {"H", "P", "Psp"}
