"""The joint state-input recovery problem (paper eq. joint_reconstruction_stable), as data.

    minimise   1/2 int rho((H(t) - H_m(t)) / sigma) w(t) dt  +  (lambda / sigma) R(P_sp)
    over       H(t), P(t), P_sp(t)
    subject to dH/dt = f_H(H, P, P_sp),  dP/dt = f_P(H, P, P_sp)          (hard, collocated)
               eps_sat <= s <= 1 - eps_sat                              (A_stab)
               -V_H <= Y <= beta_H,  D(s, Y) >= eps_deg                 (C_LI, A_stab)
               P >= P_min                                               (boundary condition)
               |ds/dt| <= M_sdot,  |dY/dt| <= M_Ydot                    (optional)

rho is least squares or Huber; sigma [bpm] is the noise level of H, estimated from the data;
the regulariser carries lambda / sigma because the best total-variation weight grows like
sigma while the data term is normalised by sigma^2: measured, one lambda then serves 1 and
3 bpm noise alike (``comparisons/bench_ocp.py``);
w(t) = 0 on samples flagged as artefacts; R is the total variation int |dP_sp/dt| dt
("tv", favours piecewise-constant P_sp), the total variation of the slope
int |d2P_sp/dt2| dt ("tv2", favours piecewise-linear P_sp: ramps and plateaus), or
int (dP_sp/dt)^2 dt ("quadratic").
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

from baroreflex.left_inverse import Margins
from baroreflex.preprocess import PreprocessConfig

SCHEMES = ("trapezoidal", "radau")
REGULARIZERS = ("tv", "tv2", "quadratic")
LOSSES = ("least_squares", "huber")


@dataclass(frozen=True)
class OCPConfig:
    """Settings of the inverse OCP. Defaults were chosen by ``comparisons/bench_ocp.py``.

    Attributes:
        scheme, degree: collocation ("trapezoidal", or "radau" of degree 1-3).
        regularizer, lam: R and lambda (P_sp in mmHg, t in s); R is weighted by lambda/sigma.
        loss, huber_delta: data fidelity; Huber threshold in units of sigma.
        noise_bpm: sigma; None estimates it from the data (robust MAD of H - smoothed H).
        margins: eps_sat, eps_deg of A_stab.
        P_min: lower bound on P [mmHg]; None disables it.
        li_constraints: how C_LI (-V_H <= Y <= beta_H) and D >= eps_deg are imposed, always
            as hard constraints. "bounds": at collocation points Y = Y(s) holds exactly, so
            both reduce to an interval of s, imposed as bounds on q (exact, and 30 % faster
            than rows). "explicit": as nonlinear constraint rows on Y and D.
        M_sdot [s^-1], M_Ydot [s^-3]: optional bounds on |ds/dt|, |dY/dt|.
        max_violation_s: data outside C_LI for longer than this is infeasible (no estimate);
            shorter runs are artefacts, given zero data weight and flagged.
        misfit_sigmas, misfit_min_bpm, misfit_window_s: a fit whose running RMS residual
            (over ``misfit_window_s``) exceeds both ``misfit_sigmas`` sigma and
            ``misfit_min_bpm`` for longer than ``max_violation_s`` is reported as the model
            failing to follow the data (the bpm floor matters on smooth real data, where
            sigma is small).
        window_samples, overlap_samples: recordings longer than ``window_samples`` are
            solved in overlapping windows, blended linearly over the overlap.
        max_iter, tol: IPOPT limits.
        verbose: print IPOPT's log.
    """

    scheme: str = "trapezoidal"
    degree: int = 1
    regularizer: str = "tv2"
    lam: float = 1.0
    loss: str = "least_squares"
    huber_delta: float = 1.345
    noise_bpm: float | None = None
    margins: Margins = field(default_factory=Margins)
    P_min: float | None = 60.0
    li_constraints: str = "bounds"
    M_sdot: float | None = None
    M_Ydot: float | None = None
    max_violation_s: float = 5.0
    misfit_sigmas: float = 3.0
    misfit_min_bpm: float = 3.0
    misfit_window_s: float = 5.0
    window_samples: int = 12000
    overlap_samples: int = 1000
    max_iter: int = 200
    tol: float = 1e-8
    verbose: bool = False
    preprocess: PreprocessConfig = field(default_factory=PreprocessConfig)

    def __post_init__(self):
        if self.scheme not in SCHEMES:
            raise ValueError(f"scheme must be one of {SCHEMES}, got {self.scheme!r}")
        if self.scheme == "radau" and self.degree not in (1, 2, 3):
            raise ValueError("radau degree must be 1, 2 or 3")
        if self.regularizer not in REGULARIZERS:
            raise ValueError(f"regularizer must be one of {REGULARIZERS}")
        if self.loss not in LOSSES:
            raise ValueError(f"loss must be one of {LOSSES}")
        if self.li_constraints not in ("bounds", "explicit"):
            raise ValueError("li_constraints must be 'bounds' or 'explicit'")
        if self.lam < 0 or self.huber_delta <= 0:
            raise ValueError("lam must be >= 0 and huber_delta > 0")
        if self.window_samples < 50 or not 0 <= 2 * self.overlap_samples < self.window_samples:
            raise ValueError("need window_samples >= 50 and 0 <= 2 overlap < window")

    def structure_key(self) -> tuple:
        """What fixes the NLP's structure (with the problem size and the parameters)."""
        return (self.scheme, self.degree, self.regularizer, self.loss, self.P_min,
                self.li_constraints, self.M_sdot, self.M_Ydot, self.margins, self.max_iter,
                self.tol, self.verbose)

    def to_dict(self) -> dict:
        return asdict(self)
