import numpy as np
from baroinv.baroreflex.config import from_mapping, override
from baroinv.baroreflex.data.synthetic import scenario
from baroinv.baroreflex.estimators.adaptive import WindowChoice, choose_window_s, gcv_curve
from baroinv.baroreflex.estimators.algebraic import AlgebraicConfig
from baroinv.baroreflex.estimators.algebraic import estimate as algebraic
from baroinv.inverse_ocp.problem import OCPConfig
from baroinv.inverse_ocp.solve import estimate as ocp


def _recs():
    slow = next(scenario("slow", duration_s=300.0).recordings(1, seed=9))
    fast = next(scenario("fast", duration_s=300.0).recordings(1, seed=9))
    return slow, fast


def test_window_choice_is_deterministic_and_follows_the_dynamics():
    slow, fast = _recs()
    w_slow, info = choose_window_s(slow.H, 0.2)
    assert choose_window_s(slow.H.copy(), 0.2) == (w_slow, info)
    w_fast, _ = choose_window_s(fast.H, 0.2)
    assert w_fast < 8.0 < w_slow  # fast dynamics need short windows, slow ones long
    scores = gcv_curve(slow.H, 0.2, (2.0, 12.7))
    assert np.all(np.isfinite(scores))


def test_gcv_minimum_is_at_the_least_squares_window_on_a_polynomial():
    t = np.arange(0, 600, 0.2)
    H = 90 + 1e-6 * (t - 300) ** 3 / 100 + np.random.default_rng(2).normal(0, 1, t.size)
    w, _ = choose_window_s(H, 0.2, WindowChoice())
    assert w >= 20.0  # a cubic: no bias at any window, so wide windows win


def test_chosen_values_are_recorded_and_config_fixes_them():
    slow, _ = _recs()
    est = algebraic(slow)
    sm = est.extra["smoothing"]
    assert sm["window_chosen_from_data"] and sm["savgol_window_s"] in WindowChoice().grid_s
    fixed = from_mapping(AlgebraicConfig, {"window": {"adaptive": False},
                                           "preprocess": {"savgol_window_s": 7.0}})
    est2 = algebraic(slow, config=fixed)
    assert est2.extra["smoothing"] == {"savgol_window_s": 7.0, "window_chosen_from_data": False}
    o = ocp(slow)
    assert o.extra["lam_chosen_from_data"] and o.extra["smoothing"] == sm
    lam, lam_tv = OCPConfig().weights(sm["savgol_window_s"],
                                      o.extra["prior_mean"].get("rms_mmHg"))
    assert o.extra["lam"] == lam and o.extra["lam_tv"] == lam_tv
    o2 = ocp(slow)
    assert o2.extra["lam"] == o.extra["lam"]
    np.testing.assert_array_equal(o2.Psp, o.Psp)
    o3 = ocp(slow, config=override(OCPConfig(), lam=0.3))
    assert o3.extra["lam"] == 0.3 and not o3.extra["lam_chosen_from_data"]
    assert o3.extra["lam_tv"] == lam_tv  # still from the window
    o4 = ocp(slow, config=override(OCPConfig(), lam=0.3, lam_tv=0.2))
    assert (o4.extra["lam"], o4.extra["lam_tv"]) == (0.3, 0.2)
