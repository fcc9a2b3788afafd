"""Domain-randomised training data for the amortized network.

Recording i of seed S (deterministic per (S, i)):
    dynamics     the suite's slow or fast set-point class (``fast_fraction`` fast), with
                 parameters from the prior (``baroinv.neural.prior``);
    corruption   either white noise of ``noise_bpm`` (uniform 0-3 bpm), or (with odds
                 ``beats_fraction``) beat-quantised heart rate with 3 ms beat jitter, 0-3 %
                 ectopic beats and 0-1 bpm white noise
                 (``baroinv.baroreflex.data.synthetic.corrupt``);
    truth        the simulated H, P and P_sp (5 Hz).

All draws of a batch are simulated together (one vectorised RK4), and a draw whose true s
leaves [0.05, 0.95] is dropped rather than redrawn (its index is skipped; the count is
reported). Training seeds and the benchmark's held-out seeds never overlap: see
``TRAINING_SEEDS`` in ``baroinv.neural.windowed_train``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np
from baroinv.baroreflex.data.recording import Recording
from baroinv.baroreflex.data.synthetic import StackedParameters, SyntheticConfig, corrupt
from baroinv.baroreflex.estimators.preprocess import PreprocessConfig, filter_heart_rate
from baroinv.baroreflex.model.equations import baroreflex_activation, equilibrium
from baroinv.baroreflex.model.simulate import simulate
from baroinv.baroreflex.model.units import hz_to_bpm
from baroinv.neural.context import context_features
from baroinv.neural.prior import ParameterPrior, RandomisedFast, RandomisedSlow


def input_preprocessing() -> PreprocessConfig:
    """The network's preprocessing: 5 Hz grid, Hampel despiking, 2 s cubic Savitzky-Golay
    (a light smoothing that keeps the respiratory band; the network does the rest)."""
    return PreprocessConfig(fs_hz=5.0, savgol_window_s=2.0)


@dataclass(frozen=True)
class DataConfig:
    n_recordings: int = 960
    duration_s: float = 300.0
    dt_sim_s: float = 0.02
    fast_fraction: float = 0.5
    noise_bpm: tuple[float, float] = (0.0, 3.0)
    beats_fraction: float = 0.3
    ectopic_rate: tuple[float, float] = (0.0, 0.03)
    beats_noise_bpm: tuple[float, float] = (0.0, 1.0)
    beat_jitter_s: float = 0.003
    batch: int = 64
    prior: ParameterPrior = field(default_factory=ParameterPrior)

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class TrainingSet:
    """Arrays (N, T) on a common 5 Hz grid t [s]: the network's input H_in [bpm] and
    dH_in [bpm/s] (smoothed), the truth H [bpm], P, Psp [mmHg]; ``params`` per recording."""

    t: np.ndarray
    H_in: np.ndarray
    dH_in: np.ndarray
    H: np.ndarray
    P: np.ndarray
    Psp: np.ndarray
    context: np.ndarray  # (N, N_CONTEXT): ``baroinv.neural.context`` of each recording
    params: list
    dropped: int = 0


def smoothed_input(rec: Recording) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(t [s], H [bpm], dH/dt [bpm/s], context) of the network's preprocessing of ``rec``;
    ``context`` is the recording-level conditioning of ``baroinv.neural.context``."""
    f = filter_heart_rate(rec, input_preprocessing())
    H_in = hz_to_bpm(f.H)
    return f.t, H_in, hz_to_bpm(f.dH), context_features(f.H_measured, H_in, f.dt)


def _corruption(rng, cfg: DataConfig, duration_s: float) -> SyntheticConfig:
    base = dict(duration_s=duration_s, dt_sim_s=0.02, fs_hz=5.0)
    if rng.random() < cfg.beats_fraction:
        return SyntheticConfig(**base, beats=True, beat_jitter_s=cfg.beat_jitter_s,
                               ectopic_rate=float(rng.uniform(*cfg.ectopic_rate)),
                               noise_bpm=float(rng.uniform(*cfg.beats_noise_bpm)))
    return SyntheticConfig(**base, noise_bpm=float(rng.uniform(*cfg.noise_bpm)))


def simulate_training_set(cfg: DataConfig, seed: int, progress=None) -> TrainingSet:
    """``cfg.n_recordings`` draws of seed ``seed`` (fewer by the dropped ones)."""
    keep = round(1.0 / (cfg.dt_sim_s * 5.0))
    t_fine = np.arange(0.0, cfg.duration_s + 0.5 * cfg.dt_sim_s, cfg.dt_sim_s)
    slow = RandomisedSlow(duration_s=cfg.duration_s, prior=cfg.prior)
    fast = RandomisedFast(duration_s=cfg.duration_s, prior=cfg.prior)
    out = {k: [] for k in ("H_in", "dH_in", "H", "P", "Psp", "context", "params")}
    dropped, t_out = 0, None
    for first in range(0, cfg.n_recordings, cfg.batch):
        idx = range(first, min(cfg.n_recordings, first + cfg.batch))
        rngs = [np.random.default_rng([seed, i, 7919]) for i in idx]
        draws = []
        for rng in rngs:
            sc = fast if rng.random() < cfg.fast_fraction else slow
            Psp, _ = sc.draw_setpoint(rng, t_fine)
            draws.append((Psp, sc.draw_params(rng, None)))
        ps = [d[1] for d in draws]
        x0 = np.array([equilibrium(float(d[0][0]), d[1]) for d in draws])
        traj = simulate(t_fine, np.stack([d[0] for d in draws]), StackedParameters(ps),
                        x0=(x0[:, 0], x0[:, 1]), keep_every=keep)
        t_out = traj.t - traj.t[0]
        for j, rng in enumerate(rngs):
            s = baroreflex_activation(traj.P[j], traj.Psp[j], ps[j])
            if not (0.05 <= s.min() and s.max() <= 0.95):
                dropped += 1
                continue
            H_true = hz_to_bpm(traj.H[j])
            H_meas, _ = corrupt(t_out, H_true, _corruption(rng, cfg, cfg.duration_s), rng)
            _, H_in, dH_in, ctx = smoothed_input(Recording(t_out, H_meas, name="train"))
            for k, v in (("H_in", H_in), ("dH_in", dH_in), ("H", H_true), ("P", traj.P[j]),
                         ("Psp", traj.Psp[j]), ("context", ctx), ("params", ps[j])):
                out[k].append(v)
        if progress is not None:
            progress(len(idx))
    arrays = {k: np.stack(v) for k, v in out.items() if k != "params"}
    return TrainingSet(t_out, **arrays, params=out["params"], dropped=dropped)
