import numpy as np
import pytest
from baroinv.baroreflex.data.synthetic import SCENARIOS, scenario
from baroinv.baroreflex.model.equations import baroreflex_activation
from baroinv.baroreflex.model.parameters import Parameters

SHORT = {"duration_s": 120.0}


@pytest.mark.parametrize("name", list(SCENARIOS))
def test_every_scenario_is_seeded_and_inside_the_band(name):
    a = list(scenario(name, **SHORT).recordings(2, seed=5))
    b = list(scenario(name, **SHORT).recordings(3, seed=5))
    c = list(scenario(name, **SHORT).recordings(1, seed=6))
    for x, y in zip(a, b[:2], strict=True):
        np.testing.assert_array_equal(x.H, y.H)
        np.testing.assert_array_equal(x.Psp, y.Psp)
    assert not np.array_equal(a[0].Psp, c[0].Psp)
    for r in a:
        p = Parameters(**r.metadata["true_params"])
        s = baroreflex_activation(r.P, r.Psp, p)
        assert 0.05 <= s.min() and s.max() <= 0.95
        assert r.P.min() >= 60.0 - 0.05  # the floor is checked on a 0.05 s simulation
        assert r.sampling_rate == pytest.approx(5.0) and r.duration == pytest.approx(120.0)
        assert r.name.startswith(name)


def test_fast_scenario_carries_mayer_and_respiratory_power(bank):
    r = bank.scenario("fast", 1, seed=2, duration_s=300.0)[0]
    x = r.Psp - r.Psp.mean()
    f = np.fft.rfftfreq(x.size, 1 / 5.0)
    power = np.abs(np.fft.rfft(x)) ** 2
    mayer = power[(f >= 0.05) & (f <= 0.15)].sum()
    resp = power[(f > 0.15) & (f <= 0.4)].sum()
    slow = bank.scenario("slow", 1, seed=2, duration_s=300.0)[0]
    y = slow.Psp - slow.Psp.mean()
    slow_power = np.abs(np.fft.rfft(y)) ** 2
    assert mayer > 3 * slow_power[(f >= 0.05) & (f <= 0.15)].sum()
    assert resp > 3 * slow_power[(f > 0.15) & (f <= 0.4)].sum()
    rises = r.metadata["setpoint"]["steps"]["rise"]
    assert rises and all(2.0 <= x <= 10.0 for x in rises)


def test_mismatch_records_perturbed_true_parameters():
    recs = list(scenario("mismatch", **SHORT).recordings(3, seed=1))
    nominal = Parameters().to_dict()
    for r in recs:
        true = r.metadata["true_params"]
        ratios = np.array([true[k] / nominal[k] for k in nominal])
        assert np.all((ratios >= 0.8) & (ratios <= 1.2)) and np.any(np.abs(ratios - 1) > 0.05)
    assert recs[0].metadata["true_params"] != recs[1].metadata["true_params"]


def test_corruptions_of_beats_and_noisy():
    beats = next(scenario("beats", **SHORT).recordings(1, seed=3))
    assert beats.metadata["ectopic_beats"] > 0
    # sample-and-hold: H changes only at beats, so most consecutive samples repeat
    assert np.mean(np.diff(beats.H) == 0) > 0.5
    assert 0.3 < beats.metadata["noise_realised_bpm"] < 1.5
    noisy = next(scenario("noisy", **SHORT).recordings(1, seed=3))
    assert noisy.metadata["noise_realised_bpm"] == pytest.approx(3.0, rel=0.15)


def test_unknown_scenario_and_bad_options_are_clear_errors():
    with pytest.raises(ValueError, match="unknown scenario"):
        scenario("sloww")
    with pytest.raises(ValueError, match="divides"):
        scenario("fast", fs_hz=3.0)


def test_a_truth_below_the_ocps_pressure_floor_is_redrawn():
    """Seed 640's second mismatch recording was drawn with P down to 56 mmHg, below the OCP's
    P_min of 60, whose estimate then failed given the true parameters; it is redrawn."""
    from baroinv.inverse_ocp.solve import estimate

    floored = list(scenario("mismatch").generate_indices([1], 640))[0]
    assert floored.P.min() >= 60.0 - 0.05
    unfloored = list(scenario("mismatch", P_floor_mmHg=None).generate_indices([1], 640))[0]
    assert unfloored.P.min() < 57.0
    est = estimate(floored, params=Parameters(**floored.metadata["true_params"]))
    assert est.ok, est.message
