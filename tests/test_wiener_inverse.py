"""The Wiener inverse and reference: linearisation identities, small-signal recovery."""

import numpy as np
import pytest
from baroinv.baroreflex.estimators.wiener import (
    band_average,
    linearise,
    operating_setpoint,
    spectrum_estimate,
)
from baroinv.baroreflex.model.equations import equilibrium, rates
from baroinv.baroreflex.model.parameters import Parameters
from baroinv.baroreflex.model.simulate import simulate
from baroinv.baroreflex.model.units import hz_to_bpm
from baroinv.comparisons.studies.wiener_reference import wiener_setpoint

P = Parameters()


def test_jacobians_match_finite_differences():
    lin = linearise(100.0, P)
    x0, e = np.array([lin.H0_bpm / 60.0, lin.P0]), 1e-6

    def f(x, u):
        return np.array(rates(x[0], x[1], u, P))

    A = np.column_stack([(f(x0 + e * d, 100.0) - f(x0 - e * d, 100.0)) / (2 * e)
                         for d in np.eye(2)])
    B = (f(x0, 100.0 + e) - f(x0, 100.0 - e)) / (2 * e)
    np.testing.assert_allclose(lin.A, A, rtol=1e-6, atol=1e-9)
    np.testing.assert_allclose(lin.B, B, rtol=1e-6, atol=1e-9)


def test_zero_frequency_gain_is_the_equilibrium_slope():
    """G(0) = -60 e1' A^-1 B is the slope of the equilibrium heart rate in the set-point."""
    h = 1e-4
    slope = (hz_to_bpm(equilibrium(100.0 + h, P)[0])
             - hz_to_bpm(equilibrium(100.0 - h, P)[0])) / (2 * h)
    G_H, G_P = linearise(100.0, P).transfer(0.0)[:, 0]
    assert abs(G_H.imag) < 1e-12 and abs(G_P.imag) < 1e-12
    assert G_H.real == pytest.approx(slope, rel=1e-6)
    P_slope = (equilibrium(100.0 + h, P)[1] - equilibrium(100.0 - h, P)[1]) / (2 * h)
    assert G_P.real == pytest.approx(P_slope, rel=1e-6)


def test_operating_setpoint_inverts_the_equilibrium():
    H = hz_to_bpm(equilibrium(93.0, P)[0])
    assert operating_setpoint(np.full(10, H), P) == pytest.approx(93.0, abs=1e-6)


@pytest.mark.parametrize("spectrum", ["genie", "data"])
def test_small_signal_set_point_is_recovered_from_clean_heart_rate(spectrum):
    """A 0.5 mmHg oscillation at 0.1 Hz, simulated through the nonlinear model, comes back
    from noise-free heart rate to a few percent of its amplitude (the linearisation's error)."""
    t_fine = np.arange(0.0, 400.0 + 1e-9, 0.01)
    Psp = 100.0 + 0.5 * np.sin(2 * np.pi * 0.1 * t_fine)
    traj = simulate(t_fine, Psp, P, keep_every=20)
    H = hz_to_bpm(traj.H)
    est = wiener_setpoint(traj.t, H, 1e-3, spectrum=spectrum, Psp_true=traj.Psp,
                          smoothing_hz=0.02, params=P)
    inner = slice(250, -250)
    err = np.max(np.abs(est[inner] - traj.Psp[inner]))
    assert err < 0.03, err


def test_noise_is_filtered_not_amplified():
    """With 1 bpm noise the data reference's error stays below the naive inverse's
    (1 / G(0) times the noise)."""
    rng = np.random.default_rng(0)
    t_fine = np.arange(0.0, 600.0 + 1e-9, 0.01)
    Psp = 100.0 + 3.0 * np.sin(2 * np.pi * 0.01 * t_fine)
    traj = simulate(t_fine, Psp, P, keep_every=20)
    H = hz_to_bpm(traj.H) + rng.normal(0.0, 1.0, traj.t.size)
    est = wiener_setpoint(traj.t, H, 1.0, spectrum="data", smoothing_hz=0.05, params=P)
    rmse = np.sqrt(np.mean((est - traj.Psp)[300:-300] ** 2))
    naive = 1.0 / abs(linearise(100.0, P).transfer(0.0)[0, 0])
    assert rmse < 0.3 * naive


def test_genie_spectrum_needs_the_truth():
    with pytest.raises(ValueError, match="needs the true"):
        wiener_setpoint(np.arange(10.0), np.full(10, 100.0), 1.0, spectrum="genie")
    with pytest.raises(ValueError, match="spectrum must be"):
        wiener_setpoint(np.arange(10.0), np.full(10, 100.0), 1.0, spectrum="x")


def test_operating_setpoint_outside_the_model_is_an_error_or_the_nearest_end():
    from baroinv.baroreflex.estimators.wiener import SETPOINT_RANGE

    with pytest.raises(ValueError, match="not an equilibrium"):
        operating_setpoint(np.full(10, 5.0), P)
    assert operating_setpoint(np.full(10, 5.0), P, clip=True) == SETPOINT_RANGE[0]


def test_method_recovers_p_and_psp_of_a_small_oscillation(params):
    """The registered method on clean simulated heart rate: P_sp and P come back to a few
    percent of a 1 mmHg oscillation (P through the linear transfer G_P)."""
    from baroinv.baroreflex.data.recording import Recording
    from baroinv.baroreflex.estimators import registry as methods
    from baroinv.baroreflex.estimators.wiener import WienerConfig

    t_fine = np.arange(0.0, 400.0 + 1e-9, 0.01)
    Psp = 100.0 + 1.0 * np.sin(2 * np.pi * 0.08 * t_fine)
    traj = simulate(t_fine, Psp, params, keep_every=20)
    rec = Recording(traj.t, hz_to_bpm(traj.H), traj.P, traj.Psp, name="osc")
    est = methods.get("wiener").estimate(rec, params, WienerConfig(noise_bpm=1e-3))
    inner = slice(250, -250)
    assert est.ok, est.message
    assert np.max(np.abs(est.Psp[inner] - traj.Psp[inner])) < 0.06
    assert np.max(np.abs(est.P[inner] - traj.P[inner])) < 0.06 * np.ptp(traj.P[inner])
    assert np.max(np.abs(est.H[inner] - hz_to_bpm(traj.H[inner]))) < 0.05


def test_fine_spectrum_is_gated_by_the_coarse_one_and_resolves_a_line():
    rng = np.random.default_rng(3)
    N, dt = 6000, 0.2
    t = np.arange(N) * dt
    x = 3.0 * np.sin(2 * np.pi * 0.25 * t) + rng.normal(0.0, 1.0, N)
    power = np.abs(np.fft.rfft(x)) ** 2
    df = 1.0 / (N * dt)
    S_n = float(N)  # unit-variance white noise, per bin of this FFT
    kw = dict(smoothing_hz=0.1, oversubtract=1.5)
    coarse = spectrum_estimate(power, df, S_n, **kw)
    fine = spectrum_estimate(power, df, S_n, resolution_hz=0.01, **kw)
    # zero wherever the coarse average does not clear the noise, however the fine one scatters
    assert np.all(fine[coarse == 0] == 0)
    fine_alone = np.maximum(band_average(power, df, 0.01) - 1.5 * S_n, 0.0)
    assert np.array_equal(fine[coarse > 0], fine_alone[coarse > 0])
    # the line's power is concentrated: the fine peak is near 0.1 / 0.01 times the coarse one
    line = np.argmin(np.abs(np.fft.rfftfreq(N, dt) - 0.25))
    assert fine[line] > 7 * coarse[line]
    # and the estimate keeps the line's total power within 10 %
    assert fine.sum() == pytest.approx(coarse.sum(), rel=0.1)


def test_the_length_dependent_gate_keeps_noise_out_and_lets_a_weak_line_in():
    """The coarse average of a plain periodogram of white noise over k bins scatters by
    S_n / sqrt(k) (the mirrored series' by sqrt(2) more): a gate
    1 + c / sqrt(k) keeps noise alone out at any length, where a fixed 1.5 S_n passes noise
    on a short series and a fixed 3 S_n withholds a line at twice the noise on a long one."""
    rng = np.random.default_rng(4)
    dt, kw = 0.2, dict(smoothing_hz=0.1, oversubtract=1.5, resolution_hz=0.01)

    def spectrum(x, mirrored=False, **extra):
        x = np.r_[x, x[::-1]] if mirrored else x  # as deconvolve extends the series
        power = np.abs(np.fft.rfft(x)) ** 2
        return spectrum_estimate(power, 1.0 / (x.size * dt), float(x.size), **kw | extra)

    short = rng.normal(0.0, 1.0, 600)  # 120 s: k = 12 bins, the gate is 2.6 S_n
    assert np.count_nonzero(spectrum(short)) > 0  # gated at 1.5 S_n: noise passes
    assert np.count_nonzero(spectrum(short, gate_sigmas=5.5)) == 0
    assert np.count_nonzero(spectrum(short, mirrored=True, gate_sigmas=5.5)) == 0  # k = 24
    N = 6000  # 1200 s: k = 120 bins, the gate is 1.50 S_n
    t = np.arange(N) * dt
    weak = 0.35 * np.sin(2 * np.pi * 0.25 * t) + rng.normal(0.0, 1.0, N)  # ~2.5 S_n
    line = np.argmin(np.abs(np.fft.rfftfreq(N, dt) - 0.25))
    assert spectrum(weak, oversubtract=3.0, gate_sigmas=5.5)[line] > 0
    assert spectrum(weak, oversubtract=3.0)[line] == 0  # gated at 3 S_n
    assert np.count_nonzero(spectrum(rng.normal(0.0, 1.0, N), gate_sigmas=5.5)) == 0
    assert np.count_nonzero(spectrum(rng.normal(0.0, 1.0, N), mirrored=True,
                                     gate_sigmas=5.5)) == 0
