"""Unscented Kalman filter + Rauch-Tung-Striebel smoother: the peer a researcher would pick.

State x = [H (bpm), P (mmHg), P_sp (mmHg)]; the model's dynamics for H and P (one classical
RK4 step per sample, P_sp held over the step) and a random walk for P_sp:

    x_{k+1} = F(x_k) + w_k,   w_k ~ N(0, diag(q_H, q_P, q_Psp) dt)
    z_k     = H_k + v_k,      v_k ~ N(0, sigma^2)

filterpy's ``UnscentedKalmanFilter`` (Merwe scaled sigma points) filters forward, its
``rts_smoother`` smooths backward. sigma [bpm] is the shared noise estimate
(:func:`baroinv.baroreflex.estimators.noise.estimate_noise_bpm`); samples the Hampel filter
despiked are not
used as measurements (predict only).

The random-walk intensity q_Psp [mmHg^2/s] decides how fast P_sp may move and is chosen per
recording from the data, by one of two textbook rules (``UKFConfig.q_rule``):

    cross_validation  the q on ``q_grid`` whose smoother, fitted without every
                      ``cv_every``-th measurement, predicts those held-out heart-rate samples
                      best (mean squared error; refined by a parabola in log q);
    likelihood        the q of largest marginal likelihood of the measurements (the sum of
                      the filter's innovation log-likelihoods), times a shrink factor
                      calibrated across scenario classes (``ml_shrink``).

"auto" (the default) cross-validates where the noise is white and uses the likelihood where
the heart rate is held over beats (the noise's colour,
:func:`baroinv.baroreflex.estimators.noise.residual_lag1`):
held-out samples of beat-held heart rate equal their neighbours, so cross-validation reads
any q as good and picks the largest. Where the noise is white the likelihood's q is off by
about 2 x in a direction that depends on the class - the random walk is not the set-point's
law, and the likelihood weighs the innovations' variance as well as their size - while
cross-validation scores what the smoother is for (seed 900, 4 recordings each, default /
oracle P_sp SMAPE with the likelihood: slow 1.01, noisy 1.01, fast 1.05, fast at 2.5 bpm
1.18; ``comparisons/bench/scenarios.py`` for the cross-validated figures). ``q_Psp`` fixes q.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from typing import Literal, get_args

import numpy as np
from baroinv.baroreflex.data.recording import Recording
from baroinv.baroreflex.estimators.finish import finish_estimate
from baroinv.baroreflex.estimators.metrics import MetricsConfig
from baroinv.baroreflex.estimators.preprocess import PreprocessConfig, filter_heart_rate
from baroinv.baroreflex.estimators.result import FLAG_DESPIKED, Estimate
from baroinv.baroreflex.estimators.static import static_invert
from baroinv.baroreflex.model.equations import baroreflex_activation
from baroinv.baroreflex.model.left_inverse import Margins, Y_of
from baroinv.baroreflex.model.parameters import Parameters
from baroinv.baroreflex.model.simulate import rk4_step
from baroinv.baroreflex.model.units import bpm_to_hz

METHOD = "ukf"
QRule = Literal["auto", "cross_validation", "likelihood"]
Q_RULES = get_args(QRule)
#: cross-validation needs this many held-out samples; fewer fall back to the likelihood
MIN_HELD_OUT = 20


@dataclass(frozen=True)
class UKFConfig:
    """Settings of the UKF peer.

    Attributes:
        q_Psp: random-walk intensity of P_sp [mmHg^2/s]; None chooses it per recording by
            ``q_rule`` over ``q_grid`` (refined by a parabola in log q).
        q_rule: "auto" (cross-validation where the noise is white, the likelihood where the
            heart rate is held over beats), "cross_validation" or "likelihood".
        cv_every: cross-validation holds out every ``cv_every``-th used measurement.
        ml_shrink: the factor on the maximum-likelihood q_Psp. The likelihood reads error
            that is correlated in time (beat quantisation, model error in the fast bands)
            as set-point motion, so it overestimates q_Psp: across the scenario classes
            (seeds 100 and 200, 4 recordings each of slow, fast, beats, noisy, mixed) the
            q of least P_sp SMAPE was about half the maximum-likelihood one, and 0.5 x
            kept every class within 1.07 of its oracle (1.0 x: 1.26 on beats).
        q_grid: candidates [mmHg^2/s] for that choice (log-spaced).
        ml_step_s: the likelihood is computed from measurements ``ml_step_s`` apart
            (predict-only between): heart rate formed from beat times holds its noise over
            about one beat, which the filter's white-noise model would read as signal.
        q_H: process noise intensity of H [bpm^2/s] (model error).
        q_P: process noise intensity of P [mmHg^2/s].
        noise_bpm: measurement noise sigma [bpm]; None estimates it from the data.
        sigma_alpha, sigma_beta, sigma_kappa: Merwe scaled sigma points.
        initial_std: prior standard deviations of (H bpm, P mmHg, P_sp mmHg).
    """

    q_Psp: float | None = None
    q_rule: QRule = "auto"
    cv_every: int = 5
    q_grid: tuple[float, ...] = (0.25, 1.0, 4.0, 16.0, 64.0)
    ml_step_s: float = 0.4
    ml_shrink: float = 0.5
    q_H: float = 0.01
    q_P: float = 0.1
    noise_bpm: float | None = None
    sigma_alpha: float = 0.5
    sigma_beta: float = 2.0
    sigma_kappa: float = 0.0
    initial_std: tuple[float, float, float] = (2.0, 5.0, 10.0)
    preprocess: PreprocessConfig = field(default_factory=PreprocessConfig)
    margins: Margins = field(default_factory=Margins)
    metrics: MetricsConfig = field(default_factory=MetricsConfig)

    def __post_init__(self):
        if self.q_Psp is not None and not self.q_Psp > 0:
            raise ValueError("q_Psp must be > 0 (or None to choose it from the data)")
        if self.q_rule not in Q_RULES:
            raise ValueError(f"q_rule must be one of {Q_RULES}, got {self.q_rule!r}")
        if self.cv_every < 2:
            raise ValueError("cv_every must be >= 2")
        if not self.ml_shrink > 0:
            raise ValueError("ml_shrink must be > 0")
        if not self.q_grid or min(self.q_grid) <= 0:
            raise ValueError("q_grid needs positive candidates")

    def to_dict(self) -> dict:
        return asdict(self)


def _step(x: np.ndarray, dt: float, p: Parameters) -> np.ndarray:
    """One RK4 step of the model for rows x = [H bpm, P mmHg, P_sp mmHg] (any leading shape)."""
    U = x[..., 2]
    H, P = rk4_step(x[..., 0] / 60.0, x[..., 1], U, U, dt, p)
    out = np.array(x, dtype=float, copy=True)
    out[..., 0], out[..., 1] = 60.0 * H, P
    return out


def _make_filter(dt, sigma, q_Psp, x0, p: Parameters, cfg: UKFConfig):
    from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter

    class _VectorisedUKF(UnscentedKalmanFilter):
        """The sigma points go through the dynamics in one vectorised call."""

        def compute_process_sigmas(self, dt, fx=None, **fx_args):
            sigmas = self.points_fn.sigma_points(self.x, self.P)
            self.sigmas_f = _step(sigmas, dt, p)

    points = MerweScaledSigmaPoints(3, alpha=cfg.sigma_alpha, beta=cfg.sigma_beta,
                                    kappa=cfg.sigma_kappa)
    ukf = _VectorisedUKF(dim_x=3, dim_z=1, dt=dt, hx=lambda x: x[:1],
                         fx=lambda x, dt: _step(x, dt, p), points=points)
    ukf.x = np.array(x0, dtype=float)
    ukf.P = np.diag(np.square(cfg.initial_std))
    ukf.Q = np.diag([cfg.q_H, cfg.q_P, q_Psp]) * dt
    ukf.R = np.array([[sigma**2]])
    return ukf


def run_filter(z, use, dt, sigma, q_Psp, x0, p, cfg) -> tuple:
    """Forward UKF over measurements ``z`` [bpm] (``use`` False: predict only).

    Returns filtered means (N, 3), covariances (N, 3, 3), the log marginal likelihood of
    the used measurements and the filter (for its smoother).
    """
    ukf = _make_filter(dt, sigma, q_Psp, x0, p, cfg)
    N = z.size
    xs, Ps = np.empty((N, 3)), np.empty((N, 3, 3))
    loglik = 0.0
    for k in range(N):
        if k:
            ukf.predict()
        if use[k]:
            ukf.update(z[k:k + 1])
            S = float(ukf.S[0, 0])
            y = float(ukf.y[0])
            loglik += -0.5 * (np.log(2 * np.pi * S) + y * y / S)
        xs[k], Ps[k] = ukf.x, ukf.P
    return xs, Ps, loglik, ukf


def smooth(z, use, dt, sigma, q_Psp, x0, p, cfg) -> tuple[np.ndarray, float]:
    """Filter + RTS smoother -> (smoothed means (N, 3), log marginal likelihood)."""
    xs, Ps, loglik, ukf = run_filter(z, use, dt, sigma, q_Psp, x0, p, cfg)
    xs_s, _, _ = ukf.rts_smoother(xs, Ps)
    return xs_s, loglik


def _best_on_grid(grid, score) -> float:
    """The q of largest ``score`` on the sorted ``grid``, refined by the vertex of the
    parabola (in log q) through the best grid point and its neighbours."""
    values = np.array([score[q] for q in grid])
    i = int(np.argmax(values))
    if 0 < i < len(grid) - 1:
        x = np.log(grid[i - 1:i + 2])
        a, b, _ = np.polyfit(x, values[i - 1:i + 2], 2)
        if a < 0:
            return float(np.exp(np.clip(-b / (2 * a), x[0], x[2])))
    return float(grid[i])


def choose_q_likelihood(z, use, dt, sigma, x0, p, cfg) -> tuple[float, dict]:
    """The q_Psp of largest marginal likelihood, from measurements ``cfg.ml_step_s`` apart.
    Returns q (before ``ml_shrink``) and the log-likelihood of every grid value."""
    grid = sorted(cfg.q_grid)
    m = max(1, int(round(cfg.ml_step_s / dt)))
    sub = use & (np.arange(z.size) % m == 0)  # measurements every ml_step_s only
    scores = {q: run_filter(z, sub, dt, sigma, q, x0, p, cfg)[2] for q in grid}
    return _best_on_grid(grid, scores), scores


def choose_q_cross_validation(z, use, dt, sigma, x0, p, cfg) -> tuple[float, dict]:
    """The q_Psp whose smoother, fitted without every ``cfg.cv_every``-th used measurement,
    predicts those best. Returns q and the held-out mean squared error [bpm^2] of every
    grid value."""
    grid = sorted(cfg.q_grid)
    held = use & (np.cumsum(use) % cfg.cv_every == 0)
    fit = use & ~held
    errors = {}
    for q in grid:
        xs, _ = smooth(z, fit, dt, sigma, q, x0, p, cfg)
        errors[q] = float(np.mean((xs[held, 0] - z[held]) ** 2))
    return _best_on_grid(grid, {q: -e for q, e in errors.items()}), errors


def choose_q_Psp(z, use, dt, sigma, x0, p, cfg, rule: str) -> tuple[float, dict]:
    """q_Psp [mmHg^2/s] by ``rule`` ("cross_validation" or "likelihood", the latter times
    ``cfg.ml_shrink``) and a record of the choice."""
    if rule == "cross_validation":
        q, errors = choose_q_cross_validation(z, use, dt, sigma, x0, p, cfg)
        return q, {"held_out_mse_by_q": {f"{k:g}": v for k, v in errors.items()}}
    q_ml, scores = choose_q_likelihood(z, use, dt, sigma, x0, p, cfg)
    return cfg.ml_shrink * q_ml, {
        "q_Psp_max_likelihood": q_ml,
        "log_likelihood_by_q": {f"{k:g}": v for k, v in scores.items()}}


def estimate(recording: Recording, params: Parameters | None = None,
             config: UKFConfig | None = None) -> Estimate:
    """Reconstruct H, P and P_sp of ``recording`` with the UKF + RTS smoother."""
    from baroinv.baroreflex.estimators.noise import (
        estimate_noise_bpm,
        held_over_beats,
        residual_lag1,
    )

    p = params or Parameters()
    cfg = config or UKFConfig()
    start = time.perf_counter()
    f = filter_heart_rate(recording, cfg.preprocess)
    t, dt = f.t, f.dt
    z = f.H_despiked
    use = ~f.despiked
    sigma = cfg.noise_bpm or estimate_noise_bpm(f.H_measured, dt)
    head = slice(0, max(1, min(z.size, round(5.0 / dt))))
    st = static_invert(np.array([np.median(z[head]) / 60.0]), p, cfg.margins)
    x0 = (float(np.median(z[head])), float(st["P"][0]), float(st["Psp"][0]))
    colour = residual_lag1(f.H_measured, dt)
    rule = None
    if cfg.q_Psp is None:
        rule = cfg.q_rule
        if rule == "auto":
            rule = "likelihood" if held_over_beats(colour) else "cross_validation"
        if rule == "cross_validation" and use.sum() < MIN_HELD_OUT * cfg.cv_every:
            rule = "likelihood"  # too few samples to hold out
        q, choice = choose_q_Psp(z, use, dt, sigma, x0, p, cfg, rule)
    else:
        q, choice = cfg.q_Psp, {}
    xs, loglik = smooth(z, use, dt, sigma, q, x0, p, cfg)
    H, P, Psp = xs[:, 0], xs[:, 1], xs[:, 2]
    s = baroreflex_activation(P, Psp, p)
    Hs = bpm_to_hz(H)
    Y = Y_of(Hs, np.gradient(Hs, t), p)
    seconds = time.perf_counter() - start
    return finish_estimate(
        recording, method=METHOD, t=t, H=H, P=P, Psp=Psp, s=s, Y=Y, params=p,
        margins=cfg.margins, config=cfg, seconds=seconds,
        message=f"UKF + RTS smoother, q_Psp = {q:g} mmHg^2/s",
        flags=np.where(f.despiked, int(FLAG_DESPIKED), 0),
        extra={"noise_bpm": sigma, "noise_estimated": cfg.noise_bpm is None,
               "q_Psp": q, "q_Psp_chosen_from_data": cfg.q_Psp is None,
               "q_rule": rule, "noise_color": colour, **choice,
               "log_likelihood": loglik, "despiked_samples": int(f.despiked.sum())})
