"""The empirical-Bayes Wiener inverse: the linearised model deconvolved with a set-point
spectrum estimated from the recording itself. Training-free, no tuning against truth.

Around the equilibrium of a set-point P_sp0 the model is linear, x = (H, P) and

    dx/dt = A x + B (P_sp - P_sp0),   G_H(f) = 60 e_1' (2 pi i f I - A)^-1 B   [bpm / mmHg]
                                      G_P(f) =    e_2' (2 pi i f I - A)^-1 B   [mmHg / mmHg]

P_sp0 is the set-point whose equilibrium heart rate is the recording's mean. With white
noise of level sigma [bpm] (per sample, :mod:`baroinv.baroreflex.estimators.noise`) the
linear estimator of least mean-square error is the Wiener deconvolution

    X_hat(f) = conj(G_H) S_x / (|G_H|^2 S_x + S_n) Y(f),     S_n = sigma^2 (per FFT bin),

and S_x, the set-point's power spectrum, is estimated from the heart rate (empirical Bayes):

    S_x = max(<|Y|^2> - a S_n, 0) / |G_H|^2,

<.> the average over ``smoothing_hz`` and a = ``oversubtract`` (1.5: it zeroes the bins
whose averaged power is noise alone; at a = 1 their scatter passes noise above 0.5 Hz). P is
G_P X_hat about the equilibrium's P0; H is the filter's fit G_H X_hat. The heart rate is
despiked and resampled by the shared preprocessing, not smoothed, and extended evenly before
the FFT (no jump at the wrap).

Where it is good and where not: on recordings whose set-point moves a few mmHg around its
mean under white noise (Mayer and respiratory oscillations) its spectrum lets through the
respiratory band that the OCP's prior and the algebraic inverse's window damp. It is linear
and assumes white noise, so it loses far from one operating point (slow bumps of tens of
mmHg) and on beat-held heart rate, whose noise is not white. A peer, not a default
(measurements: docs/measurements.md, "What the heart rate can give back").
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field

import numpy as np
from baroinv.baroreflex.data.recording import Recording
from baroinv.baroreflex.estimators.finish import finish_estimate
from baroinv.baroreflex.estimators.metrics import MetricsConfig
from baroinv.baroreflex.estimators.preprocess import PreprocessConfig, filter_heart_rate
from baroinv.baroreflex.estimators.result import FLAG_DESPIKED, Estimate
from baroinv.baroreflex.model.equations import baroreflex_activation, casadi_rates, equilibrium
from baroinv.baroreflex.model.left_inverse import Margins, Y_of
from baroinv.baroreflex.model.parameters import Parameters
from baroinv.baroreflex.model.units import bpm_to_hz, hz_to_bpm
from scipy.optimize import brentq

METHOD = "wiener"


@dataclass(frozen=True)
class LinearModel:
    """The model linearised at the equilibrium (H0, P0) of ``Psp0`` [mmHg]; H in s^-1."""

    Psp0: float
    H0_bpm: float
    P0: float
    A: np.ndarray  # (2, 2) Jacobian of (dH/dt, dP/dt) in (H, P)
    B: np.ndarray  # (2,) Jacobian in P_sp

    def transfer(self, f_hz) -> np.ndarray:
        """(G_H [bpm / mmHg], G_P [mmHg / mmHg]) at frequencies ``f_hz``, shape (2, n)."""
        f = np.atleast_1d(np.asarray(f_hz, float))
        M = 2j * np.pi * f[:, None, None] * np.eye(2) - self.A
        x = np.linalg.solve(M, np.broadcast_to(self.B, (f.size, 2))[..., None])[..., 0]
        return np.stack([hz_to_bpm(x[:, 0]), x[:, 1]])


def linearise(Psp0: float, params: Parameters | None = None) -> LinearModel:
    """The Jacobians of the model's rates at the equilibrium of ``Psp0`` (exact, by CasADi)."""
    import casadi as ca

    p = params or Parameters()
    H0, P0 = equilibrium(Psp0, p)
    H, P, Psp = ca.SX.sym("H"), ca.SX.sym("P"), ca.SX.sym("Psp")
    f = ca.vertcat(*casadi_rates(p)(H, P, Psp))
    jac = ca.Function("linearised_rates", [H, P, Psp],
                      [ca.jacobian(f, ca.vertcat(H, P)), ca.jacobian(f, Psp)])
    A, B = (np.array(m, float) for m in jac(H0, P0, Psp0))
    return LinearModel(float(Psp0), float(hz_to_bpm(H0)), float(P0), A, B.ravel())


#: set-points [mmHg] searched for the operating point
SETPOINT_RANGE = (20.0, 300.0)


def operating_setpoint(H_bpm, params: Parameters | None = None, *,
                       clip: bool = False) -> float:
    """The set-point [mmHg] whose equilibrium heart rate is the mean of ``H_bpm`` [bpm].

    When no set-point in :data:`SETPOINT_RANGE` has that equilibrium (parameters that do not
    fit the recording), ``clip`` returns the end of the range whose equilibrium is closest;
    otherwise that is a ValueError.
    """
    p = params or Parameters()
    target = float(np.mean(H_bpm))

    def gap(q):
        return hz_to_bpm(equilibrium(q, p)[0]) - target

    lo, hi = SETPOINT_RANGE
    g_lo, g_hi = gap(lo), gap(hi)
    if g_lo * g_hi > 0:
        if clip:
            return lo if abs(g_lo) < abs(g_hi) else hi
        raise ValueError(f"mean heart rate {target:.1f} bpm is not an equilibrium of the "
                         f"model for any set-point in {lo:g}-{hi:g} mmHg")
    return float(brentq(gap, lo, hi))


def bins_in(width_hz: float, df: float) -> int:
    """How many spectral bins ``df`` [Hz] apart a ``width_hz`` average spans (at least 1)."""
    return max(1, int(round(width_hz / df)))


def band_average(x: np.ndarray, df: float, smoothing_hz: float) -> np.ndarray:
    """Moving average of a spectrum ``x`` on bins ``df`` [Hz] apart over ``smoothing_hz``."""
    k = bins_in(smoothing_hz, df)
    return np.convolve(x, np.ones(k) / k, mode="same") if k > 1 else x


def spectrum_estimate(power, df: float, S_n: float, *, smoothing_hz: float,
                      oversubtract: float, resolution_hz: float | None = None,
                      gate_sigmas: float | None = None) -> np.ndarray:
    """The signal's share of the ``power`` spectrum (bins ``df`` [Hz] apart) over white noise
    of ``S_n`` per bin: the average over ``smoothing_hz`` less ``oversubtract`` S_n, floored
    at 0; with ``resolution_hz``, the average over that finer width, kept only where the
    coarse one is signal (a gate against the scatter of a fine average over noise-only bins).

    The gate: the coarse average exceeds ``oversubtract`` S_n, or, with ``gate_sigmas``,
    exceeds (1 + gate_sigmas / sqrt(k)) S_n over its k bins, so the threshold falls towards
    S_n as the recording grows. S_n / sqrt(k) is the standard error of a k-bin average of a
    plain periodogram of white noise (exponential bins, standard deviation S_n); the FFT of
    an evenly extended series (:func:`deconvolve`) has bins of standard deviation sqrt(2)
    S_n, of which ``gate_sigmas`` 5.5 is 3.9 standard errors."""
    coarse = band_average(power, df, smoothing_hz)
    estimate = np.maximum(coarse - oversubtract * S_n, 0.0)
    if resolution_hz is None:
        return estimate
    gate = (oversubtract if gate_sigmas is None
            else 1.0 + gate_sigmas / np.sqrt(bins_in(smoothing_hz, df)))
    fine = np.maximum(band_average(power, df, resolution_hz) - oversubtract * S_n, 0.0)
    return np.where(coarse > gate * S_n, fine, 0.0)


def deconvolve(t, H_bpm, sigma_bpm: float, lin: LinearModel, S_x=None, *,
               smoothing_hz: float = 0.05, oversubtract: float = 1.5,
               resolution_hz: float | None = None, gate_sigmas: float | None = None) -> dict:
    """Wiener deconvolution of heart rate ``H_bpm`` [bpm] on the uniform grid ``t`` [s].

    ``S_x`` is the set-point's power per bin of the evenly extended series' FFT (length
    2 N); None estimates it from the data. ``resolution_hz`` (finer than ``smoothing_hz``)
    estimates it at that resolution where the ``smoothing_hz`` average is signal (above
    ``oversubtract`` S_n, or with ``gate_sigmas`` the gate of :func:`spectrum_estimate`) and
    sets it to zero elsewhere. Returns Psp, P [mmHg] and the fitted H [bpm].
    """
    H = np.asarray(H_bpm, float)
    N, dt = H.size, float(t[1] - t[0])
    f = np.fft.rfftfreq(2 * N, dt)
    G_H, G_P = lin.transfer(f)
    Y = np.fft.rfft(np.r_[H, H[::-1]] - lin.H0_bpm)
    S_n = sigma_bpm**2 * 2 * N  # white noise of variance sigma^2, per bin of this FFT
    if S_x is None:
        S_x = spectrum_estimate(np.abs(Y) ** 2, f[1], S_n, smoothing_hz=smoothing_hz,
                                oversubtract=oversubtract,
                                resolution_hz=resolution_hz,
                                gate_sigmas=gate_sigmas) / np.abs(G_H) ** 2
    X = np.conj(G_H) * S_x / (np.abs(G_H) ** 2 * S_x + S_n) * Y

    def back(Z):
        return np.fft.irfft(Z, 2 * N)[:N]

    return {"Psp": lin.Psp0 + back(X), "P": lin.P0 + back(G_P * X),
            "H": lin.H0_bpm + back(G_H * X)}


@dataclass(frozen=True)
class WienerConfig:
    """Settings of the Wiener inverse.

    Attributes:
        smoothing_hz: resolution [Hz] of the estimated set-point spectrum.
        oversubtract: noise power subtracted from the heart rate's spectrum, in units of S_n.
        noise_bpm: sigma [bpm]; None estimates it
        (:func:`baroinv.baroreflex.estimators.noise.estimate_noise_bpm`).
        preprocess: resampling and despiking (the Savitzky-Golay smoothing is not used).
    """

    smoothing_hz: float = 0.05
    oversubtract: float = 1.5
    noise_bpm: float | None = None
    preprocess: PreprocessConfig = field(default_factory=PreprocessConfig)
    margins: Margins = field(default_factory=Margins)
    metrics: MetricsConfig = field(default_factory=MetricsConfig)

    def __post_init__(self):
        if not (self.smoothing_hz > 0 and self.oversubtract >= 0):
            raise ValueError("need smoothing_hz > 0 and oversubtract >= 0")
        if self.noise_bpm is not None and not self.noise_bpm > 0:
            raise ValueError("noise_bpm must be > 0 (or None to estimate it)")

    def to_dict(self) -> dict:
        return asdict(self)


def estimate(recording: Recording, params: Parameters | None = None,
             config: WienerConfig | None = None) -> Estimate:
    """Reconstruct H, P and P_sp of ``recording`` by the empirical-Bayes Wiener inverse."""
    from baroinv.baroreflex.estimators.noise import estimate_noise_bpm

    p = params or Parameters()
    cfg = config or WienerConfig()
    start = time.perf_counter()
    f = filter_heart_rate(recording, cfg.preprocess)
    sigma = cfg.noise_bpm or estimate_noise_bpm(f.H_measured, f.dt)
    Psp0 = operating_setpoint(f.H_despiked, p, clip=True)
    clipped = Psp0 in SETPOINT_RANGE
    lin = linearise(Psp0, p)
    out = deconvolve(f.t, f.H_despiked, sigma, lin, smoothing_hz=cfg.smoothing_hz,
                     oversubtract=cfg.oversubtract)
    H = bpm_to_hz(out["H"])
    s = baroreflex_activation(out["P"], out["Psp"], p)
    Y = Y_of(H, np.gradient(H, f.t), p)
    return finish_estimate(
        recording, method=METHOD, t=f.t, H=out["H"], P=out["P"], Psp=out["Psp"], s=s, Y=Y,
        params=p, margins=cfg.margins, config=cfg, seconds=time.perf_counter() - start,
        message=f"Wiener inverse linearised at P_sp0 = {lin.Psp0:.1f} mmHg"
        + (" (the end of the searched range: the mean heart rate is no equilibrium of "
           "these parameters)" if clipped else ""),
        flags=np.where(f.despiked, int(FLAG_DESPIKED), 0),
        extra={"noise_bpm": sigma, "noise_estimated": cfg.noise_bpm is None,
               "operating_setpoint_mmHg": lin.Psp0, "operating_setpoint_clipped": clipped,
               "despiked_samples": int(f.despiked.sum())})
