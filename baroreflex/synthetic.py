"""The paper's synthetic dataset (paper section VIII.C) and realistic corruptions.

Each recording is driven by a P_sp envelope: a random baseline plus three successive
bump-shaped modulations, each with a random rise, plateau, decay and amplitude. The envelope
is simulated on a 5 ms grid and kept at the output rate (1 in 20 for 10 Hz, as in the paper).

Random ranges (uniform; for durations under 1000 s the rise/plateau/decay ranges shrink in
proportion, so that three bumps always fit):

    baseline   80 .. 110 mmHg
    amplitude -20 .. +40 mmHg     (so P_sp stays in 60 .. 150 mmHg)
    rise       15 .. 60 s,  plateau 20 .. 120 s,  decay 15 .. 80 s

Bump k lives in the k-th third of the record at a random offset. Edges use the C2
"smootherstep" 6x^5 - 15x^4 + 10x^3, so dH/dt and d2H/dt2 stay continuous. With nominal
parameters these ranges give H of about 86-119 bpm, inside the reachable band.

Corruptions, applied on the output grid in this order:
    beats     heart rate formed from beat times: beats fall where the integral of H crosses
              an integer; each sample holds 60/RR of the last completed beat.
    ectopic   a fraction of beats carries a spike of +-15..30 bpm for one RR interval.
    noise     additive white Gaussian noise of ``noise_bpm`` standard deviation.

Everything is deterministic per (seed, index): recording i is the same whatever ``n`` is.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import asdict, dataclass

import numpy as np

from baroreflex.parameters import Parameters
from baroreflex.recording import Recording
from baroreflex.simulate import simulate
from baroreflex.units import hz_to_bpm


@dataclass(frozen=True)
class SyntheticConfig:
    """Settings of the synthetic dataset (defaults: the paper's, at 10 Hz)."""

    duration_s: float = 1000.0
    dt_sim_s: float = 0.005
    fs_hz: float = 10.0
    noise_bpm: float = 0.0
    beats: bool = False
    ectopic_rate: float = 0.0
    ectopic_bpm: tuple[float, float] = (15.0, 30.0)
    baseline_mmhg: tuple[float, float] = (80.0, 110.0)
    amplitude_mmhg: tuple[float, float] = (-20.0, 40.0)
    rise_s: tuple[float, float] = (15.0, 60.0)
    plateau_s: tuple[float, float] = (20.0, 120.0)
    decay_s: tuple[float, float] = (15.0, 80.0)

    def __post_init__(self):
        keep = self.dt_sim_s * self.fs_hz
        if self.duration_s < 30 or self.fs_hz <= 0 or abs(1 / keep - round(1 / keep)) > 1e-9:
            raise ValueError(
                f"need duration >= 30 s and an output rate that divides 1/dt_sim "
                f"({1 / self.dt_sim_s:g} Hz); got fs={self.fs_hz:g} Hz, "
                f"duration={self.duration_s:g} s"
            )
        if not 0 <= self.ectopic_rate < 0.5 or self.noise_bpm < 0:
            raise ValueError("ectopic_rate must be in [0, 0.5) and noise_bpm >= 0")

    @property
    def keep_every(self) -> int:
        return round(1.0 / (self.dt_sim_s * self.fs_hz))

    def to_dict(self) -> dict:
        return asdict(self)


def smootherstep(x):
    """C2 ramp from 0 (x <= 0) to 1 (x >= 1)."""
    x = np.clip(x, 0.0, 1.0)
    return x * x * x * (x * (6.0 * x - 15.0) + 10.0)


def draw_envelope(rng: np.random.Generator, cfg: SyntheticConfig) -> dict:
    """Random envelope description: baseline and three bumps (times in s, mmHg)."""
    scale = min(1.0, cfg.duration_s / 1000.0)
    third = cfg.duration_s / 3.0
    bumps = []
    for k in range(3):
        rise = rng.uniform(*cfg.rise_s) * scale
        plateau = rng.uniform(*cfg.plateau_s) * scale
        decay = rng.uniform(*cfg.decay_s) * scale
        start = k * third + rng.uniform(0.0, max(0.0, third - rise - plateau - decay))
        bumps.append(
            {
                "start": start,
                "rise": rise,
                "plateau": plateau,
                "decay": decay,
                "amplitude": rng.uniform(*cfg.amplitude_mmhg),
            }
        )
    return {"baseline": rng.uniform(*cfg.baseline_mmhg), "bumps": bumps}


def envelope(t: np.ndarray, desc: dict) -> np.ndarray:
    """Evaluate an envelope description on times ``t`` [s] -> P_sp [mmHg]."""
    out = np.full_like(t, desc["baseline"], dtype=float)
    for b in desc["bumps"]:
        up = smootherstep((t - b["start"]) / b["rise"])
        down = smootherstep((t - b["start"] - b["rise"] - b["plateau"]) / b["decay"])
        out += b["amplitude"] * (up - down)
    return out


def beat_times(t: np.ndarray, H_bpm: np.ndarray) -> np.ndarray:
    """Times [s] where the beat phase (integral of H) crosses an integer."""
    phase = np.concatenate([[0.0], np.cumsum(0.5 * (H_bpm[1:] + H_bpm[:-1]) * np.diff(t))]) / 60
    beats = np.arange(1.0, np.floor(phase[-1]) + 1.0)
    return np.interp(beats, phase, t)


def heart_rate_from_beats(t: np.ndarray, beats: np.ndarray) -> np.ndarray:
    """Sample-and-hold of 60/RR [bpm] of the last completed beat on the grid ``t``."""
    rr_bpm = 60.0 / np.diff(beats)
    idx = np.searchsorted(beats[1:], t, side="right") - 1
    return rr_bpm[np.clip(idx, 0, rr_bpm.size - 1)]


def add_ectopic_spikes(t, H_bpm, beats, rate, amplitude, rng) -> tuple[np.ndarray, int]:
    """Add +-amplitude spikes lasting one RR interval to a fraction ``rate`` of beats."""
    H = H_bpm.copy()
    chosen = np.flatnonzero(rng.random(beats.size - 1) < rate)
    for k in chosen:
        size = rng.uniform(*amplitude) * rng.choice([-1.0, 1.0])
        H[(t >= beats[k]) & (t < beats[k + 1])] += size
    return H, int(chosen.size)


def generate(
    n: int,
    seed: int = 0,
    config: SyntheticConfig | None = None,
    params: Parameters | None = None,
    batch: int = 250,
    progress=None,
) -> Iterator[Recording]:
    """Yield ``n`` synthetic recordings (t [s], H [bpm], P and Psp [mmHg]).

    ``progress`` is an optional callable receiving the (fractional) number of recordings
    finished since its last call (e.g. ``tqdm.update``). Recordings are simulated ``batch``
    at a time, vectorised.
    """
    cfg = config or SyntheticConfig()
    p = params or Parameters()
    t_fine = np.arange(0.0, cfg.duration_s + 0.5 * cfg.dt_sim_s, cfg.dt_sim_s)
    for first in range(0, n, batch):
        idx = range(first, min(n, first + batch))
        rngs = [np.random.default_rng([seed, i]) for i in idx]
        descs = [draw_envelope(rng, cfg) for rng in rngs]
        Psp_fine = np.stack([envelope(t_fine, d) for d in descs])
        share = _BatchProgress(progress, len(idx))
        traj = simulate(t_fine, Psp_fine, p, keep_every=cfg.keep_every, progress=share.step)
        for j, i in enumerate(idx):
            H_true = hz_to_bpm(traj.H[j])
            H_meas, info = corrupt(traj.t, H_true, cfg, rngs[j])
            yield Recording(
                traj.t - traj.t[0],
                H_meas,
                traj.P[j],
                traj.Psp[j],
                name=f"sim_{seed}_{i:04d}",
                metadata={"seed": seed, "index": i, "envelope": descs[j], **info},
            )
        share.finish()


class _BatchProgress:
    """Turns the simulator's fractions into recordings done, never overshooting a batch."""

    def __init__(self, progress, size: int):
        self.progress, self.size, self.reported = progress, size, 0.0

    def step(self, fraction: float) -> None:
        inc = min(fraction * self.size, 0.999 * self.size - self.reported)
        if self.progress is not None and inc > 0:
            self.reported += inc
            self.progress(inc)

    def finish(self) -> None:
        if self.progress is not None:
            self.progress(self.size - self.reported)


def corrupt(t, H_true_bpm, cfg: SyntheticConfig, rng) -> tuple[np.ndarray, dict]:
    """Apply the configured corruptions (beats, ectopic spikes, noise) to a true H [bpm]."""
    H = H_true_bpm
    info = {}
    if cfg.beats or cfg.ectopic_rate > 0:
        beats = beat_times(t, H_true_bpm)
        if cfg.beats:
            H = heart_rate_from_beats(t, beats)
        if cfg.ectopic_rate > 0:
            H, count = add_ectopic_spikes(t, H, beats, cfg.ectopic_rate, cfg.ectopic_bpm, rng)
            info["ectopic_beats"] = count
    if cfg.noise_bpm > 0:
        H = H + rng.normal(0.0, cfg.noise_bpm, size=H.shape)
    return H, info
