"""Honest defaults of the shared pipeline: what the levels rest on, refusals, bounds."""

import numpy as np
import pytest
from baroinv.baroreflex.data.recording import Recording
from baroinv.baroreflex.estimators.result import BOUND_RUN_S, Flag, Status
from baroinv.baroreflex.model.parameters import Parameters
from baroinv.baroreflex.run.calibration import Calibration
from baroinv.baroreflex.run.pipeline import CALIBRATION_RESIDUAL_LIMIT_MMHG, estimate_recording


def resting(name="rest", seconds=300.0, level=80.0, seed=0):
    t = np.arange(0.0, seconds, 0.2)
    H = level + 2.0 * np.sin(2 * np.pi * 0.1 * t) + np.random.default_rng(seed).normal(0, .3,
                                                                                       t.size)
    return Recording(t, H, name=name)


def test_uncalibrated_real_data_says_its_levels_are_nominal():
    est = estimate_recording(resting(), "algebraic")
    assert est.status == Status.FLAGGED and np.all(est.flagged(Flag.NOMINAL_LEVELS))
    assert "nominal H0 and DeltaV" in est.message and "--calibrate" in est.message
    calibrated = estimate_recording(resting(), "algebraic", calibration=Calibration("rest"))
    assert not calibrated.flagged(Flag.NOMINAL_LEVELS).any()
    given = estimate_recording(resting(), "algebraic", params=Parameters().with_(H0_bpm=90.0))
    assert not given.flagged(Flag.NOMINAL_LEVELS).any()


def test_simulated_data_with_truth_is_not_flagged_nominal():
    from baroinv.baroreflex.data.synthetic import SyntheticConfig, generate

    rec = next(generate(1, seed=2, config=SyntheticConfig(duration_s=200, fs_hz=5)))
    assert not estimate_recording(rec, "algebraic").flagged(Flag.NOMINAL_LEVELS).any()


def test_refusal_outside_the_band_suggests_calibration():
    low = resting(level=52.0)  # below the nominal band (58.7 bpm), inside one for H0 ~ 93
    est = estimate_recording(low, "ocp")
    assert est.status == Status.FAILED
    assert "reachable band" in est.message and "calibrating H0" in est.message
    # calibrated, the band covers the data (the OCP may still refuse for other reasons: with
    # H0 at 59 bpm and nominal DeltaV the pressure sits on P_min)
    again = estimate_recording(low, "ocp", calibration=Calibration("rest"))
    assert "reachable band" not in again.message
    assert estimate_recording(low, "algebraic", calibration=Calibration("rest")).ok


def test_a_poor_bp_calibration_is_flagged_in_the_status():
    rec = resting()
    P = np.where(np.arange(rec.t.size) % 2 == 0, 40.0, 200.0)  # no model follows this
    rec = Recording(rec.t, rec.H, P=P, name="zigzag")
    est = estimate_recording(rec, "algebraic", calibration=Calibration("bp"))
    rms = est.extra["calibration"]["reference_rms_mmHg"]
    assert rms > CALIBRATION_RESIDUAL_LIMIT_MMHG
    assert est.status == Status.FLAGGED and "calibration residual" in est.message


def test_a_long_stretch_on_a_bound_is_flagged():
    from baroinv.baroreflex.estimators.finish import finish_estimate
    from baroinv.baroreflex.model.left_inverse import Margins, Y_of_s

    p, m = Parameters(), Margins()
    t = np.arange(0.0, 100.0, 0.2)
    s = np.full(t.size, 0.5)
    s[(t >= 20) & (t < 20 + 2 * BOUND_RUN_S)] = m.eps_sat  # pinned 10 s
    s[(t >= 60) & (t < 60 + 0.5 * BOUND_RUN_S)] = 1 - m.eps_sat  # 2.5 s: not flagged
    P = np.full(t.size, 90.0)
    P[(t >= 80) & (t < 90)] = 60.0  # on P_min for 10 s
    est = finish_estimate(None, method="test", t=t, H=np.full(t.size, 80.0), P=P, Psp=P,
                          s=s, Y=Y_of_s(s, p), params=p, margins=m, config={}, seconds=0.0,
                          P_min=60.0)
    on = est.flagged(Flag.ON_BOUND)
    expected = ((t >= 20) & (t < 30)) | ((t >= 80) & (t < 90))
    assert np.array_equal(on, expected)
    assert est.status == Status.FLAGGED and "on a bound" in est.message


@pytest.mark.parametrize("flag", list(Flag))
def test_every_flag_describes_itself(flag):
    assert flag.describe() == flag.name.lower().replace("_", " ")
