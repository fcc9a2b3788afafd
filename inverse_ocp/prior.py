"""The prior mean of P_sp: the empirical-Bayes Wiener inverse's band above a cut-off.

The OCP's regulariser is R(P_sp - m), the total variation of the slope of the set-point's
deviation from a prior mean m [mmHg]. With m = 0 (the paper's problem) the prior favours
ramps and plateaus, which is right for slow set-point changes and damps oscillations: on
recordings with Mayer waves and respiratory sinus arrhythmia most of the OCP's error is in
the respiratory band (``python -m baroinv.comparisons.studies.wiener_reference``). The Wiener
inverse of the
linearised model (:mod:`baroinv.baroreflex.estimators.wiener`), whose set-point spectrum is
estimated
from the same heart rate, keeps those bands; it is worse below them, where slow bumps take
the model far from its operating point. So m is that filter's estimate above
``cutoff_hz``,

    m = F^-1[ g(f) F[Wiener(H)] ],    g(f) = (1 + tanh((f - f_c) / (f_c / 4))) / 2,

(on the evenly extended series, zero phase), and the OCP, solving the nonlinear problem with
its hard constraints, keeps the filter's oscillations where its data term has no reason to
move away from them and its own tv2 solution below f_c. lambda is the OCP's own rule times
``lam_factor`` (1.5). Measured on seeds 600-620 (fast, slow, noisy, mismatch; 12 recordings
each) and on the 14 white-noise recordings of the mixed class of seeds 500-630: a factor 2
helped slow, noisy and mismatch by about 5 % but cost up to 24 % on one fast mixed recording
at 1.8 bpm; 1 kept those classes where they were without a mean and was never worse on a
mixed recording; 1.5 is within 1.5 % of 2 on the classes and at most 1.09 x no mean on a
mixed recording (class mean 0.0089 against 0.0092 without a mean). Over all 28 white-noise
mixed recordings of seeds 500-630, with the 0.01 Hz spectrum below: mean 0.00823 at 1.5,
0.00844 at 2, 0.00867 at 2.5, 0.0088 without a mean; the worst recording 1.22 x its score
without a mean at 1.5 (1.41 at 2).

The Wiener filter assumes white noise. Heart rate held over each beat has correlated error,
which the filter passes as set-point power (seed 580 ``beats``: error RMS 0.7 mmHg above
0.5 Hz against the OCP's 0.01), so ``kind = "auto"`` uses m only where the noise's colour
(:func:`baroinv.baroreflex.estimators.noise.residual_lag1`) says it is white, and where the
recording's mean
heart rate is an equilibrium of the parameters (else the linearisation describes nothing).
Constants chosen on seeds 530 and 560 (fast, slow, noisy; the over-subtraction also on 120 s
and 240 s fast recordings of seeds 700/710) and checked on others
(``comparisons/bench/scenarios.py``); see the README's scenario tables.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from baroinv.baroreflex.estimators.noise import held_over_beats, residual_lag1
from baroinv.baroreflex.estimators.wiener import (
    SETPOINT_RANGE,
    deconvolve,
    linearise,
    operating_setpoint,
)
from baroinv.baroreflex.model.parameters import Parameters

KINDS = ("auto", "wiener", "none")


@dataclass(frozen=True)
class PriorMean:
    """Where the OCP's regulariser is centred.

    Attributes:
        kind: "auto" (the Wiener band where the noise is white, else none), "wiener"
            (always), "none" (m = 0: R(P_sp), the paper's problem).
        cutoff_hz: f_c [Hz], where the mean hands over from the OCP's own prior to the filter.
        lam_factor: lambda's factor when a mean is used (and lambda is chosen from the data).
        smoothing_hz, resolution_hz: the Wiener filter's spectral estimate
            (:func:`baroinv.baroreflex.estimators.wiener.spectrum_estimate`): the heart rate's
            power is
            averaged over ``resolution_hz`` (0.01 Hz) where its average over
            ``smoothing_hz`` (0.1 Hz, the gate) clears the noise (``gate_sigmas``), and is
            zero elsewhere. Set-point oscillations are narrow-band (the Mayer and
            respiratory rhythms hold their frequency for minutes), and a fine average lets
            the filter pass their peaks and withhold the noise between them; the coarse gate
            keeps the scatter of fine averages over noise-only bins out (the ``wiener``
            filter ungated at 0.01 Hz passed 0.1 mmHg RMS above 0.5 Hz, fast seeds
            600/640). Measured with the gate at 3 x the noise, on fast, seeds 600-620 (12
            recordings): P_sp SMAPE 0.00505 against 0.00526 with one 0.05 Hz average,
            0.00506 at 0.005 Hz (seeds 600/640: 0.00528 at 0.02 Hz, 0.00522 at 0.01 Hz);
            slow, noisy and mismatch within 0.5 %; fast at 3 bpm (700/710) 0.01552 against
            0.01559. None, or ``resolution_hz = smoothing_hz`` (in a config file), uses the
            ``smoothing_hz`` average alone (the latter still gated by ``gate_sigmas``,
            which is stricter than the subtraction only below about 40 s).
        resolution_periods: the fine average spans at least this many of the recording's
            own frequency bins 1 / T (T its duration [s]): on short recordings 0.01 Hz is
            one or two bins, whose scatter the gate does not remove (fast, seeds 720-750,
            16 recordings: 60 s 0.00570 at 3 / T = 0.05 Hz against 0.00582 at 0.01 Hz and
            0.00574 with one 0.05 Hz average; 120 s 0.00537 at 0.025 Hz against 0.00541
            and 0.00540). From 300 s on, 0.01 Hz governs.
        gate_sigmas: the gate passes a band whose ``smoothing_hz`` average exceeds
            1 + 5.5 / sqrt(k) times the noise's power over the average's k bins
            (:func:`baroinv.baroreflex.estimators.wiener.spectrum_estimate`; 3.9 standard errors of
            that average under noise alone): 1.50 on a 600 s recording, 2.1 at 120 s, 2.6
            at 60 s. None (from Python; TOML has no null) gates at ``oversubtract`` (3)
            instead, as before this rule, which withheld every band whose signal is below
            twice the noise: fast at 2.5 bpm (seeds 900/910, 8 recordings) P_sp SMAPE
            0.01151 against 0.01276 (gates 1.25 x / 1.5 x / 2 x / 3 x at 600 s: 0.01154,
            0.01151, 0.01219, 0.01273); at 3 bpm (700/710) 0.01337 against 0.01552; at
            2 bpm (920/930) 0.00966 against 0.01065. Where the
            spectral average has fewer bins a fixed low gate lets noise through (120 s fast,
            seeds 720-750: 0.00647 at 1.5 x, 0.00537 at 3 x, 0.00528 by this rule; 0.0125
            against 0.0129 at 2.5 bpm); slow, noisy and mismatch are unchanged at four
            digits (seeds 600/640 and 610/650), the white-noise mixed recordings of seeds
            500-630 (28) improve from 0.00823 to 0.00765 (worst 1.22 x no mean, unchanged).
        oversubtract: noise power subtracted from the averaged spectrum, in units of the
            noise's power per bin. The noise power is subtracted
            3 x here (the ``wiener`` method: 1.5 x): a bin of noise passed into m costs the
            OCP more than a bin of signal withheld, which its own fit recovers, and on short
            recordings the spectral average has few bins and more scatter (fast, 120 s,
            seeds 720/730: P_sp SMAPE 0.0073 at 1.5 x, 0.0057 at 3 x, 0.0065 without a mean;
            600 s recordings 0-2 % better; measured with one 0.05 Hz average gated at the
            same 3 x). Since the gate is ``gate_sigmas``, the subtraction decides how much of
            a band that passes goes in, not which bands pass: 2 x and 3 x are within 1.3 %
            of each other on fast at 600 s and 120 s, 1 and 2.5 bpm (seeds as above).
    """

    kind: str = "auto"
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
