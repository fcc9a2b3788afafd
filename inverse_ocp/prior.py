"""The prior mean of P_sp: the empirical-Bayes Wiener inverse's band above a cut-off.

The OCP's regulariser is R(P_sp - m), the total variation of the slope of the set-point's
deviation from a prior mean m [mmHg]. With m = 0 (the paper's problem) the prior favours
ramps and plateaus and damps the Mayer and respiratory oscillations. The Wiener inverse of
the linearised model (:mod:`baroinv.baroreflex.estimators.wiener`), its set-point spectrum
estimated from the same heart rate, keeps those bands and is worse below them. So m is that
filter's estimate above ``cutoff_hz``,

    m = F^-1[ g(f) F[Wiener(H)] ],    g(f) = (1 + tanh((f - f_c) / (f_c / 4))) / 2,

(on the evenly extended series, zero phase), and the OCP keeps the filter's oscillations
where its data term has no reason to move away from them and its own solution below f_c.

The filter assumes white noise, so ``kind = "auto"`` uses m only where the noise's colour
(:func:`baroinv.baroreflex.estimators.noise.residual_lag1`) says it is white and where the
recording's mean heart rate is an equilibrium of the parameters. How the constants were
chosen: docs/measurements.md ("inverse_ocp/prior.py").
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np
from baroinv.baroreflex.estimators.noise import held_over_beats, residual_lag1
from baroinv.baroreflex.estimators.wiener import (
    SETPOINT_RANGE,
    deconvolve,
    linearise,
    operating_setpoint,
)
from baroinv.baroreflex.model.parameters import Parameters

Kind = Literal["auto", "wiener", "none"]
KINDS = get_args(Kind)


@dataclass(frozen=True)
class PriorMean:
    """Where the OCP's regulariser is centred.

    Attributes:
        kind: "auto" (the Wiener band where the noise is white, else none), "wiener"
            (always), "none" (m = 0: R(P_sp), the paper's problem).
        cutoff_hz: f_c [Hz], where the mean hands over from the OCP's own prior to the filter;
            0.1 Hz: the OCP is better below, the filter above.
        lam_factor: lambda's factor when a mean is used (and lambda is chosen from the data);
            1.5: close to 2's gain on slow, noisy and mismatch without 2's loss on fast mixed.
        smoothing_hz: width [Hz] of the gate's spectral average (0.1 Hz): a band passes where
            this average clears the noise.
        resolution_hz: width [Hz] of the fine spectral average inside the gate (0.01 Hz; None:
            the ``smoothing_hz`` average alone): the narrow-band rhythms' peaks pass, the noise
            between them does not (:func:`baroinv.baroreflex.estimators.wiener.spectrum_estimate`).
        resolution_periods: the fine average spans at least this many frequency bins 1 / T of a
            recording of T seconds (3): on short recordings one or two bins scatter too much.
        gate_sigmas: the gate passes a band whose ``smoothing_hz`` average exceeds
            1 + gate_sigmas / sqrt(k) times the noise's power over its k bins (5.5: 1.5 x on
            600 s, 2.1 x on 120 s); None gates at ``oversubtract`` instead.
        oversubtract: noise power subtracted from the averaged spectrum, in units of the
            noise's power per bin (3; the ``wiener`` method uses 1.5): a bin of noise passed
            into m costs the OCP more than a bin of signal withheld.
    """

    kind: Kind = "auto"
    cutoff_hz: float = 0.1
    lam_factor: float = 1.5
    smoothing_hz: float = 0.1
    oversubtract: float = 3.0
    resolution_hz: float | None = 0.01
    resolution_periods: float = 3.0
    gate_sigmas: float | None = 5.5

    def __post_init__(self):
        if self.kind not in KINDS:
            raise ValueError(f"prior kind must be one of {KINDS}, got {self.kind!r}")
        if not (self.cutoff_hz > 0 and self.lam_factor > 0 and self.smoothing_hz > 0
                and self.oversubtract >= 0):
            raise ValueError("need cutoff_hz, lam_factor, smoothing_hz > 0, oversubtract >= 0")
        if self.resolution_hz is not None and not 0 < self.resolution_hz <= self.smoothing_hz:
            raise ValueError("need 0 < resolution_hz <= smoothing_hz (or None)")
        if not self.resolution_periods >= 0:
            raise ValueError("need resolution_periods >= 0")
        if self.gate_sigmas is not None and not self.gate_sigmas >= 0:
            raise ValueError("need gate_sigmas >= 0 (or None)")

    def resolution_for(self, duration_s: float) -> float | None:
        """The fine average's width [Hz] on a recording of ``duration_s`` [s] (None: none)."""
        if self.resolution_hz is None:
            return None
        return min(max(self.resolution_hz, self.resolution_periods / duration_s),
                   self.smoothing_hz)


def high_band(x: np.ndarray, dt: float, cutoff_hz: float) -> np.ndarray:
    """The part of ``x`` (sampled every ``dt`` [s]) above ``cutoff_hz``: zero-phase, on the
    evenly extended series, with a tanh transition a quarter of the cut-off wide; its mean
    is zero."""
    x = np.asarray(x, float)
    x = x - x.mean()  # the gain at 0 Hz is small, not zero
    N = x.size
    f = np.fft.rfftfreq(2 * N, dt)
    gain = 0.5 * (1.0 + np.tanh((f - cutoff_hz) / (0.25 * cutoff_hz)))
    return np.fft.irfft(np.fft.rfft(np.r_[x, x[::-1]]) * gain, 2 * N)[:N]


def prior_mean(t, H_bpm, H_measured_bpm, sigma_bpm: float, params: Parameters,
               config: PriorMean) -> tuple[np.ndarray | None, dict]:
    """(m [mmHg] on the grid ``t`` or None for m = 0, record for the estimate's JSON).

    ``H_bpm`` is the despiked heart rate the OCP fits, ``H_measured_bpm`` the same before
    despiking (its residual's colour decides "auto")."""
    dt = float(t[1] - t[0])
    colour = residual_lag1(H_measured_bpm, dt)
    record = {"kind": "none", "noise_color": colour}
    if config.kind == "none":
        return None, record | {"reason": "kind none"}
    if config.kind == "auto" and held_over_beats(colour):
        return None, record | {"reason": "noise held over beats (residual lag-1 > 0)"}
    Psp0 = operating_setpoint(H_bpm, params, clip=True)
    if config.kind == "auto" and Psp0 in SETPOINT_RANGE:
        return None, record | {"reason": "mean heart rate is no equilibrium of the parameters"}
    lin = linearise(Psp0, params)
    resolution = config.resolution_for(len(t) * dt)
    filtered = deconvolve(t, H_bpm, sigma_bpm, lin, smoothing_hz=config.smoothing_hz,
                          oversubtract=config.oversubtract, resolution_hz=resolution,
                          gate_sigmas=config.gate_sigmas)["Psp"]
    m = high_band(filtered, dt, config.cutoff_hz)
    return m, record | {"kind": "wiener", "cutoff_hz": config.cutoff_hz,
                        "resolution_hz": resolution, "gate_sigmas": config.gate_sigmas,
                        "operating_setpoint_mmHg": Psp0,
                        "rms_mmHg": float(np.sqrt(np.mean(m**2)))}
