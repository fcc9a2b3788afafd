import numpy as np
import pytest
from baroinv.baroreflex.data.recording import Recording
from baroinv.baroreflex.data.synthetic import scenario
from baroinv.baroreflex.estimators import registry as methods
from baroinv.baroreflex.estimators.static import estimate as static_estimate
from baroinv.baroreflex.estimators.static import static_invert
from baroinv.baroreflex.model.equations import equilibrium
from baroinv.baroreflex.model.parameters import Parameters


def test_static_inverts_equilibria_exactly_sample_by_sample(params):
    Psp = np.linspace(60.0, 140.0, 41)
    eq = np.array([equilibrium(u, params) for u in Psp])
    r = static_invert(eq[:, 0], params)
    np.testing.assert_allclose(r["P"], eq[:, 1], rtol=1e-10)
    np.testing.assert_allclose(r["Psp"], Psp, rtol=1e-10)
    assert r["in_A_stab"].all()
    other = Parameters(H0_bpm=90.0, DeltaV=60.0)
    eq2 = equilibrium(110.0, other)
    assert static_invert(np.array([eq2[0]]), other)["Psp"][0] == pytest.approx(110.0, rel=1e-10)


def test_static_estimate_on_a_constant_recording(params):
    H, P = equilibrium(95.0, params)
    t = np.arange(0, 120, 0.2)
    rec = Recording(t, np.full(t.size, 60 * H), np.full(t.size, P), np.full(t.size, 95.0))
    est = static_estimate(rec, params)
    np.testing.assert_allclose(est.Psp, 95.0, rtol=1e-9)
    np.testing.assert_allclose(est.P, P, rtol=1e-9)
    assert est.metrics["Psp"]["smape"] < 1e-9


def test_static_and_ukf_are_registered_with_margins():
    for name in ("static", "ukf"):
        m = methods.get(name)
        assert hasattr(m.default_config(), "margins")


def test_ukf_tracks_a_slow_recording_and_records_its_choice():
    from baroinv.baroreflex.estimators.ukf import UKFConfig
    from baroinv.baroreflex.estimators.ukf import estimate as ukf

    rec = next(scenario("slow", duration_s=200.0).recordings(1, seed=3))
    cfg = UKFConfig(q_grid=(0.25, 1.0, 4.0))
    est = ukf(rec, config=cfg)
    assert est.ok and est.extra["q_Psp"] > 0 and est.extra["q_Psp_chosen_from_data"]
    assert est.extra["noise_color"] < 0 and est.extra["q_rule"] == "cross_validation"
    errors = {float(k): v for k, v in est.extra["held_out_mse_by_q"].items()}
    assert sorted(errors) == list(cfg.q_grid)
    best = min(errors, key=errors.get)  # the refined q lies beside the best grid value
    assert best / 4.0 <= est.extra["q_Psp"] <= best * 4.0
    assert est.metrics["Psp"]["nrmse"] < 0.5 * est.metrics["Psp"]["constant_nrmse"]
    again = ukf(rec, config=cfg)
    assert again.extra["q_Psp"] == est.extra["q_Psp"]
    np.testing.assert_array_equal(again.Psp, est.Psp)


def test_ukf_uses_the_shrunk_likelihood_on_beat_held_heart_rate():
    from baroinv.baroreflex.estimators.ukf import UKFConfig
    from baroinv.baroreflex.estimators.ukf import estimate as ukf

    held = next(scenario("beats", duration_s=200.0).recordings(1, seed=3))
    est = ukf(held, config=UKFConfig(q_grid=(0.25, 1.0, 4.0)))
    assert est.extra["noise_color"] > 0 and est.extra["q_rule"] == "likelihood"
    assert est.extra["q_Psp"] == pytest.approx(0.5 * est.extra["q_Psp_max_likelihood"])


def test_ukf_cross_validation_finds_the_intensity_of_a_true_random_walk(params):
    """Where P_sp is the filter's own random walk (intensity q_true [mmHg^2/s]) and the
    noise white, the cross-validated q is q_true to within a factor 2 (300 s at 5 Hz).

    One run of the sweep ``python -m baroinv.comparisons.bench.ukf_random_walk`` (q_true
    0.25-8, three seeds); the same recording as the sweep's (q_true 0.5, seed 1)."""
    from baroinv.comparisons.bench.ukf_random_walk import chosen_q, random_walk_recording

    q_true = 0.5
    assert q_true / 2 < chosen_q(random_walk_recording(q_true, 1), params) < 2 * q_true


def test_ukf_falls_back_to_the_likelihood_where_too_few_samples_can_be_held_out(params):
    from baroinv.baroreflex.estimators.ukf import MIN_HELD_OUT, UKFConfig
    from baroinv.baroreflex.estimators.ukf import estimate as ukf

    H, P = equilibrium(95.0, params)
    t = np.arange(MIN_HELD_OUT * 5 - 1) * 0.2
    H_bpm = 60 * H + np.random.default_rng(0).normal(0.0, 1.0, t.size)
    est = ukf(Recording(t, H_bpm), params, config=UKFConfig(q_rule="cross_validation"))
    assert est.extra["q_rule"] == "likelihood" and np.isfinite(est.extra["q_Psp"])


def test_ukf_config_refuses_an_unknown_rule():
    from baroinv.baroreflex.estimators.ukf import UKFConfig

    with pytest.raises(ValueError, match="q_rule"):
        UKFConfig(q_rule="gcv")
    with pytest.raises(ValueError, match="cv_every"):
        UKFConfig(cv_every=1)


def test_static_window_candidates_start_at_the_floor(bank):
    from baroinv.baroreflex.estimators.adaptive import WindowChoice
    from baroinv.baroreflex.estimators.static import MIN_WINDOW_S, StaticConfig
    from baroinv.baroreflex.estimators.static import estimate as static_estimate

    assert min(StaticConfig().window.grid_s) >= MIN_WINDOW_S
    rec = bank.scenario("fast", 1, seed=1, duration_s=300)[0]
    unrestricted = static_estimate(rec, config=StaticConfig(window=WindowChoice()))
    assert unrestricted.extra["smoothing"]["savgol_window_s"] < MIN_WINDOW_S  # GCV: 2.5 s
    assert static_estimate(rec).extra["smoothing"]["savgol_window_s"] >= MIN_WINDOW_S


def test_static_window_floor_is_longer_on_beat_held_heart_rate(bank):
    from dataclasses import replace

    from baroinv.baroreflex.data.synthetic import Fast
    from baroinv.baroreflex.estimators.static import (
        BEAT_HELD_MIN_WINDOW_S,
        MIN_WINDOW_S,
        StaticConfig,
    )

    held = next(Fast(duration_s=300, beats=True, noise_bpm=0.5, beat_jitter_s=0.003,
                     ectopic_rate=0.02)  # the beat-held kind of the mixed class
                .recordings(1, seed=1))
    white = bank.scenario("fast", 1, seed=1, duration_s=300)[0]
    on_held = static_estimate(held).extra["smoothing"]
    on_white = static_estimate(white).extra["smoothing"]
    assert on_held["noise_color"] > 0 > on_white["noise_color"]
    assert on_held["candidates_from_s"] >= BEAT_HELD_MIN_WINDOW_S
    assert on_held["savgol_window_s"] >= BEAT_HELD_MIN_WINDOW_S
    assert on_white["candidates_from_s"] == pytest.approx(MIN_WINDOW_S)
    same = replace(StaticConfig(), window=replace(StaticConfig().window,
                                                  beat_held_min_s=MIN_WINDOW_S))
    assert static_estimate(held, config=same).extra["smoothing"]["candidates_from_s"] \
        == pytest.approx(MIN_WINDOW_S)
