"""The joint state-input recovery problem (paper eq. joint_reconstruction_stable), as data.

    minimise   1/2 int rho((H(t) - H_m(t)) / sigma) w(t) dt  +  (lambda / sigma) R(P_sp - m)
    over       H(t), P(t), P_sp(t)
    subject to dH/dt = f_H(H, P, P_sp),  dP/dt = f_P(H, P, P_sp)          (hard, collocated)
               eps_sat <= s <= 1 - eps_sat                              (A_stab)
               -V_H <= Y <= beta_H,  D(s, Y) >= eps_deg                 (C_LI, A_stab)
               P >= P_min                                               (boundary condition)
               |ds/dt| <= M_sdot,  |dY/dt| <= M_Ydot                    (optional)

rho is least squares or Huber; sigma [bpm] is the noise level of H, estimated from the data;
the regulariser carries lambda / sigma so that one lambda serves every noise level;
w(t) = 0 on samples flagged as artefacts; R is the total variation int |dP_sp/dt| dt
("tv", favours piecewise-constant P_sp), the total variation of the slope
int |d2P_sp/dt2| dt ("tv2", favours piecewise-linear P_sp: ramps and plateaus), their sum
int |d2P_sp/dt2| dt + (lambda_tv / lambda) int |dP_sp/dt| dt ("tv2+tv", the default:
ramps, and plateaus held flat where the data allow), or int (dP_sp/dt)^2 dt ("quadratic");
m(t) is a prior mean of P_sp chosen from the data (the empirical-Bayes Wiener inverse's
band above 0.1 Hz where the noise is white, else 0: :mod:`baroinv.inverse_ocp.prior`).

The settings are kept apart the way rockit keeps them apart:

    OCPProblem           what is solved: loss, regulariser, bounds and margins
    Weighting            lambda, sigma and m: NLP parameters, chosen per recording from the data
    TranscriptionConfig  how the problem becomes an NLP: collocation scheme, C_LI as bounds/rows
    SolverOptions        IPOPT limits and verbosity
    WindowConfig         long recordings in overlapping windows
    AcceptanceRules      when a solved recording is refused (data outside C_LI, misfit)
    BandOptions          the credible band's level and calibration (not part of the NLP)

An NLP is built from (problem, transcription, solver), the size and the model parameters, and
from nothing else (:meth:`OCPConfig.nlp_key`), so two configs share an NLP exactly when those
agree.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Literal, get_args

import numpy as np
from baroinv.baroreflex.estimators.adaptive import WindowChoice, lambda_from_window
from baroinv.baroreflex.estimators.preprocess import PreprocessConfig
from baroinv.baroreflex.model.left_inverse import Margins
from baroinv.inverse_ocp.prior import PriorMean

Scheme = Literal["trapezoidal", "radau"]
Regularizer = Literal["tv", "tv2", "tv2+tv", "quadratic"]
Loss = Literal["least_squares", "huber"]
LIConstraints = Literal["bounds", "explicit"]
SCHEMES, REGULARIZERS, LOSSES, LI_CONSTRAINTS = (
    get_args(x) for x in (Scheme, Regularizer, Loss, LIConstraints))


@dataclass(frozen=True)
class OCPProblem:
    """What is solved. Every field shapes the NLP.

    Attributes:
        regularizer: R ("tv", "tv2", "tv2+tv" or "quadratic"; P_sp in mmHg, t in s).
        loss, huber_delta: data fidelity; Huber threshold in units of sigma.
        margins: eps_sat, eps_deg of A_stab.
        P_min: lower bound on P [mmHg]; None disables it.
        M_sdot [s^-1], M_Ydot [s^-3]: optional bounds on |ds/dt|, |dY/dt|.
    """

    regularizer: Regularizer = "tv2+tv"
    loss: Loss = "least_squares"
    huber_delta: float = 1.345
    margins: Margins = field(default_factory=Margins)
    P_min: float | None = 60.0
    M_sdot: float | None = None
    M_Ydot: float | None = None

    def __post_init__(self):
        if self.regularizer not in REGULARIZERS:
            raise ValueError(f"regularizer must be one of {REGULARIZERS}")
        if self.loss not in LOSSES:
            raise ValueError(f"loss must be one of {LOSSES}")
        if self.huber_delta <= 0:
            raise ValueError("huber_delta must be > 0")


@dataclass(frozen=True)
class Weighting:
    """Weights of the objective, passed to the NLP as parameters (no rebuild when they change).

    Attributes:
        lam: lambda, the weight of the slope's total variation (weighted by lambda / sigma);
            None chooses it per recording: lam_ref (w / lam_window_ref_s) ^ lam_exponent, w
            the smoothing window chosen by ``window``
            (:mod:`baroinv.baroreflex.estimators.adaptive`), times ``tv_lam_factor`` as far as
            the TV term is on.
        lam_tv: the weight of P_sp's own total variation in "tv2+tv" (weighted by
            lam_tv / sigma); None chooses it from the same window: ``tv_ref`` times a ramp
            rho(w) from 0 at w = ``tv_on_s[0]`` to 1 at ``tv_on_s[1]``, linear in log w. A long
            window says ramps and plateaus, which the TV of P_sp holds flat; a short one says
            P_sp moves all the time, where it would damp the oscillations.
        noise_bpm: sigma [bpm]; None estimates it from the data
            (:mod:`baroinv.baroreflex.estimators.noise`).
        lam_ref, lam_window_ref_s [s], lam_exponent: lambda's rule from the window (0.5, 12.7 s,
            1.5: fitted across the scenario suite).
        tv_ref: lam_tv where the TV term is fully on (0.4).
        tv_on_s: the windows [s] where the TV term starts and is fully on ((10, 12.7): on the
            GCV grid it is on from 12.7 s; fast recordings choosing 8-10 s lost to it).
        tv_lam_factor: lambda's factor where the TV term is on (0.5).
        tv_mean_rms_max_mmHg: the TV term is off, whatever the window, where the prior mean m
            carries more than this RMS [mmHg] (0.3: P_sp then oscillates and is flat nowhere).
        window: the per-recording smoothing-window choice (warm start, admissibility check,
            and lambda when ``lam`` is None).
        prior: the prior mean m of P_sp the regulariser is centred on, R(P_sp - m)
            (:mod:`baroinv.inverse_ocp.prior`); when one is used and ``lam`` is None, lambda is
            multiplied by ``prior.lam_factor``.

    How these constants were measured: docs/measurements.md ("inverse_ocp/problem.py").
    """

    lam: float | None = None
    lam_tv: float | None = None
    noise_bpm: float | None = None
    lam_ref: float = 0.5
    lam_window_ref_s: float = 12.7
    lam_exponent: float = 1.5
    tv_ref: float = 0.4
    tv_on_s: tuple[float, float] = (10.0, 12.7)
    tv_lam_factor: float = 0.5
    tv_mean_rms_max_mmHg: float = 0.3
    window: WindowChoice = field(default_factory=WindowChoice)
    prior: PriorMean = field(default_factory=PriorMean)

    def __post_init__(self):
        if self.lam is not None and self.lam < 0:
            raise ValueError("lam must be >= 0 (or None to choose it from the data)")
        if self.lam_tv is not None and self.lam_tv < 0:
            raise ValueError("lam_tv must be >= 0 (or None to choose it from the data)")
        if self.noise_bpm is not None and not self.noise_bpm > 0:
            raise ValueError("noise_bpm must be > 0 (or None to estimate it)")
        if not (self.lam_ref > 0 and self.lam_window_ref_s > 0):
            raise ValueError("lam_ref and lam_window_ref_s must be > 0")
        if not (self.tv_ref >= 0 and 0 < self.tv_lam_factor <= 1
                and self.tv_mean_rms_max_mmHg >= 0):
            raise ValueError("tv_ref and tv_mean_rms_max_mmHg must be >= 0 and tv_lam_factor "
                             "in (0, 1]")
        if not (len(self.tv_on_s) == 2 and 0 < self.tv_on_s[0] < self.tv_on_s[1]):
            raise ValueError("tv_on_s must be two windows [s], 0 < start < end")

    def tv_share(self, window_s: float, mean_rms_mmHg: float | None = None) -> float:
        """rho(w) in [0, 1]: how far the TV term is on for smoothing window ``window_s`` [s]
        and a prior mean of RMS ``mean_rms_mmHg`` [mmHg] (None: no mean)."""
        if mean_rms_mmHg is not None and mean_rms_mmHg > self.tv_mean_rms_max_mmHg:
            return 0.0
        lo, hi = self.tv_on_s
        return float(np.clip(np.log(window_s / lo) / np.log(hi / lo), 0.0, 1.0))

    def lambda_for(self, window_s: float, mean_rms_mmHg: float | None = None,
                   with_tv: bool = False) -> float:
        """The lambda used with smoothing window ``window_s`` [s], a prior mean of RMS
        ``mean_rms_mmHg`` [mmHg] (None: no mean), beside the TV term when ``with_tv``."""
        if self.lam is not None:
            return self.lam
        lam = lambda_from_window(window_s, self.lam_ref, self.lam_window_ref_s,
                                 self.lam_exponent)
        if with_tv:
            lam *= 1.0 - (1.0 - self.tv_lam_factor) * self.tv_share(window_s, mean_rms_mmHg)
        return lam if mean_rms_mmHg is None else lam * self.prior.lam_factor

    def lambda_tv_for(self, window_s: float, mean_rms_mmHg: float | None = None) -> float:
        """The weight of P_sp's total variation in "tv2+tv" for window ``window_s`` [s] and
        a prior mean of RMS ``mean_rms_mmHg`` [mmHg] (None: no mean)."""
        if self.lam_tv is not None:
            return self.lam_tv
        return self.tv_ref * self.tv_share(window_s, mean_rms_mmHg)


@dataclass(frozen=True)
class TranscriptionConfig:
    """How the problem becomes an NLP.

    Attributes:
        scheme, degree: collocation ("trapezoidal", the default: Radau was as accurate and
            slower; or "radau" of degree 1-3).
        li_constraints: how C_LI (-V_H <= Y <= beta_H) and D >= eps_deg are imposed, always
            as hard constraints. "bounds" (default): at collocation points Y = Y(s) holds
            exactly, so both reduce to an interval of s, imposed as bounds on q (exact, and
            faster than rows). "explicit": as nonlinear constraint rows on Y and D.
    """

    scheme: Scheme = "trapezoidal"
    degree: int = 1
    li_constraints: LIConstraints = "bounds"

    def __post_init__(self):
        if self.scheme not in SCHEMES:
            raise ValueError(f"scheme must be one of {SCHEMES}, got {self.scheme!r}")
        if self.scheme == "radau" and self.degree not in (1, 2, 3):
            raise ValueError("radau degree must be 1, 2 or 3")
        if self.li_constraints not in LI_CONSTRAINTS:
            raise ValueError(f"li_constraints must be one of {LI_CONSTRAINTS}")


@dataclass(frozen=True)
class SolverOptions:
    """IPOPT's limits; ``verbose`` prints its log.

    ``min_refinement_steps`` and ``constr_mult_init_max`` are IPOPT options of the same
    names, set below IPOPT's defaults (1 and 1000): the Newton step is refined only when its
    residual asks for it, and the constraint multipliers start at zero (the warm start is
    the algebraic inverse). Same estimates, less time."""

    max_iter: int = 200
    tol: float = 1e-8
    verbose: bool = False
    min_refinement_steps: int = 0
    constr_mult_init_max: float = 0.0

    def __post_init__(self):
        if self.max_iter < 1 or not self.tol > 0:
            raise ValueError("max_iter must be >= 1 and tol > 0")
        if self.min_refinement_steps < 0 or self.constr_mult_init_max < 0:
            raise ValueError("min_refinement_steps and constr_mult_init_max must be >= 0")


@dataclass(frozen=True)
class WindowConfig:
    """Recordings longer than one window are solved in overlapping windows of one reused
    NLP, blended linearly where they overlap.

    Attributes:
        window_samples: the most samples one NLP holds (4000: IPOPT takes more iterations on
            a longer window, so a few thousand samples are cheapest per sample).
        overlap_s: the time [s] neighbouring windows share (60 s: a window's edge moves the
            estimate over a time, not a number of samples; 60 s keeps the windowed P_sp
            within a few % of the estimation error of one solve).
        min_overlaps: the largest window is at least this many overlaps long, so the shared
            samples cost at most about 1 / (min_overlaps - 1) of the solve; at sampling rates
            above ``window_samples / (min_overlaps * overlap_s)`` (6.7 Hz by default) the
            largest window grows with the rate (no cap: 250 Hz gives 150 000 samples).
    """

    window_samples: int = 4000
    overlap_s: float = 60.0
    min_overlaps: int = 10

    def __post_init__(self):
        if self.window_samples < 50:
            raise ValueError("need window_samples >= 50")
        if self.overlap_s < 0:
            raise ValueError("need overlap_s >= 0")
        if self.min_overlaps < 3:
            raise ValueError("need min_overlaps >= 3 (a window must hold both its overlaps)")

    def samples(self, dt: float) -> tuple[int, int]:
        """(largest window, overlap) in samples at the sampling step ``dt`` [s]; an overlap
        under half a sample is none (the windows then meet without blending)."""
        overlap = round(self.overlap_s / dt)
        return max(self.window_samples, self.min_overlaps * overlap), overlap


@dataclass(frozen=True)
class AcceptanceRules:
    """When a recording is refused rather than estimated.

    Attributes:
        max_violation_s: data outside C_LI for longer than this [s] is infeasible (no
            estimate); shorter runs are artefacts, given zero data weight and flagged.
        misfit_sigmas, misfit_min_bpm, misfit_window_s: a fit whose running RMS residual
            (over ``misfit_window_s``) exceeds both ``misfit_sigmas`` sigma and
            ``misfit_min_bpm`` for longer than ``max_violation_s`` is reported as the model
            failing to follow the data (the bpm floor matters on smooth real data, where
            sigma is small).
    """

    max_violation_s: float = 5.0
    misfit_sigmas: float = 3.0
    misfit_min_bpm: float = 3.0
    misfit_window_s: float = 5.0


@dataclass(frozen=True)
class BandOptions:
    """The central credible band of P and P_sp (:mod:`baroinv.inverse_ocp.uncertainty`).

    Attributes:
        level: probability of the central band (0.9); 0 turns bands off.
        scale: calibration factor on the Laplace standard deviation (1.135), fitted on
            simulated recordings so that every scenario's 90 % coverage stays inside
            [0.85, 0.95]. It covers what the Laplace spread does not see: the regularisation
            bias on fast set-point changes and the prior mean's own error.
        tv_smoothing: eps of the locally quadratic TV / TV2 prior, as a multiple of the RMS
            slope change of the solution.
    """

    level: float = 0.9
    scale: float = 1.135
    tv_smoothing: float = 0.1

    def __post_init__(self):
        if not 0.0 <= self.level < 1.0:
            raise ValueError("band level must be in [0, 1) (0 turns bands off)")
        if not (self.scale > 0 and self.tv_smoothing > 0):
            raise ValueError("band scale and tv_smoothing must be > 0")


@dataclass(frozen=True)
class OCPConfig:
    """Settings of the inverse OCP, grouped as in the module docstring.

    In TOML: ``[ocp.problem]``, ``[ocp.problem.margins]``, ``[ocp.weighting]``,
    ``[ocp.transcription]``, ``[ocp.solver]``, ``[ocp.windows]``, ``[ocp.acceptance]``,
    ``[ocp.preprocess]``, ``[ocp.band]``. From Python,
    :func:`baroinv.baroreflex.config.override`
    sets a field by its own name, e.g. ``override(OCPConfig(), lam=0.1)``.
    """

    problem: OCPProblem = field(default_factory=OCPProblem)
    weighting: Weighting = field(default_factory=Weighting)
    transcription: TranscriptionConfig = field(default_factory=TranscriptionConfig)
    solver: SolverOptions = field(default_factory=SolverOptions)
    windows: WindowConfig = field(default_factory=WindowConfig)
    acceptance: AcceptanceRules = field(default_factory=AcceptanceRules)
    preprocess: PreprocessConfig = field(default_factory=PreprocessConfig)
    band: BandOptions = field(default_factory=BandOptions)

    @property
    def margins(self) -> Margins:
        return self.problem.margins

    def weights(self, window_s: float, mean_rms_mmHg: float | None = None
                ) -> tuple[float, float]:
        """(lambda, lambda_tv) for smoothing window ``window_s`` [s] and a prior mean of RMS
        ``mean_rms_mmHg`` [mmHg] (None: no mean); lambda_tv is 0 unless the regulariser is
        "tv2+tv"."""
        wt, with_tv = self.weighting, self.problem.regularizer == "tv2+tv"
        lam_tv = wt.lambda_tv_for(window_s, mean_rms_mmHg) if with_tv else 0.0
        return wt.lambda_for(window_s, mean_rms_mmHg, with_tv), lam_tv

    def nlp_key(self) -> tuple:
        """Everything the NLP is built from besides its size and the model parameters."""
        return (self.problem, self.transcription, self.solver)

    def to_dict(self) -> dict:
        return asdict(self)
