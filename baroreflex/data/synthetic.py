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
              an integer, optionally displaced by Gaussian timing jitter (``beat_jitter_s``,
              the R-peak detector's); each sample holds 60/RR of the last completed beat.
    ectopic   a fraction of beats carries a spike of +-15..30 bpm for one RR interval.
    noise     additive white Gaussian noise of ``noise_bpm`` standard deviation.

Everything is deterministic per (seed, index): recording i is the same whatever ``n`` is.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import asdict, dataclass, replace

import numpy as np
from baroinv.baroreflex.data.recording import Recording
from baroinv.baroreflex.model.parameters import Parameters
from baroinv.baroreflex.model.simulate import simulate
from baroinv.baroreflex.model.units import bpm_to_hz, hz_to_bpm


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
    beat_jitter_s: float = 0.0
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
        if not 0 <= self.ectopic_rate < 0.5 or self.noise_bpm < 0 or \
                not 0 <= self.beat_jitter_s < 0.05:
            raise ValueError("ectopic_rate must be in [0, 0.5), noise_bpm >= 0 and "
                             "beat_jitter_s in [0, 0.05)")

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


def corrupt(t, H_true_bpm, cfg: SyntheticConfig, rng, with_mask: bool = False
            ) -> tuple[np.ndarray, dict]:
    """Apply the configured corruptions (beats, ectopic spikes, noise) to a true H [bpm].

    ``with_mask`` adds ``info["ectopic_mask"]``: the samples an ectopic spike touched."""
    H = H_true_bpm
    info = {}
    if cfg.beats or cfg.ectopic_rate > 0:
        beats = beat_times(t, H_true_bpm)
        if cfg.beat_jitter_s > 0:
            beats = np.sort(beats + rng.normal(0.0, cfg.beat_jitter_s, size=beats.size))
        if cfg.beats:
            H = heart_rate_from_beats(t, beats)
        if cfg.ectopic_rate > 0:
            before = H
            H, count = add_ectopic_spikes(t, H, beats, cfg.ectopic_rate, cfg.ectopic_bpm, rng)
            info["ectopic_beats"] = count
            if with_mask:
                info["ectopic_mask"] = H != before
    if cfg.noise_bpm > 0:
        H = H + rng.normal(0.0, cfg.noise_bpm, size=H.shape)
    return H, info




# ============================================================================ scenario suite
#
# Each scenario is a documented *class* of recordings: a frozen dataclass whose fields
# (duration, rate, noise, ...) are options, and whose ``recordings(n, seed)`` draws n of them,
# deterministic per (seed, index). Every recording's true trajectory stays inside the
# admissible band (s = T_p in ``s_band`` on the truth, which keeps H well inside the reachable
# band, and P >= ``P_floor_mmHg``); a draw that leaves it is redrawn from the same generator
# (at most ``max_draws``).


class StackedParameters:
    """Model parameters of B recordings as arrays of shape (B,), for a vectorised simulation.

    Offers the attributes the model equations read (``R_a`` ... ``alpha_sp``, ``H0``, ``b``).
    """

    def __init__(self, params: list[Parameters]):
        for name in Parameters.__dataclass_fields__:
            setattr(self, name, np.array([getattr(p, name) for p in params]))
        self.H0 = bpm_to_hz(self.H0_bpm)
        self.b = self.DeltaV / self.C_a


def smooth_steps(t: np.ndarray, times, rises, sizes) -> np.ndarray:
    """Sum of C2 ramps: from ``times`` [s], a change of ``sizes`` [mmHg] over ``rises`` [s]."""
    out = np.zeros_like(t, dtype=float)
    for t0, rise, size in zip(times, rises, sizes, strict=True):
        out += size * smootherstep((t - t0) / rise)
    return out


def band_oscillation(t: np.ndarray, rng, band_hz, amplitude_mmhg, components: int = 2):
    """A narrow-band oscillation [mmHg]: ``components`` sinusoids with frequencies uniform in
    ``band_hz``, random phases, amplitude-modulated by +-30 % with a period of 60-200 s; the
    amplitude is drawn uniformly in ``amplitude_mmhg``. Returns (signal, description)."""
    amp = rng.uniform(*amplitude_mmhg)
    freqs = rng.uniform(*band_hz, size=components)
    phases = rng.uniform(0, 2 * np.pi, size=components)
    mod_period = rng.uniform(60.0, 200.0)
    mod_phase = rng.uniform(0, 2 * np.pi)
    modulation = 1.0 + 0.3 * np.sin(2 * np.pi * t / mod_period + mod_phase)
    x = sum(np.sin(2 * np.pi * f * t + ph) for f, ph in zip(freqs, phases, strict=True))
    x = amp * modulation * x / components
    return x, {"amplitude": amp, "freqs_hz": freqs.tolist(), "mod_period_s": mod_period}


@dataclass(frozen=True)
class Scenario:
    """A class of simulated recordings; the options every scenario shares.

    Attributes:
        duration_s, fs_hz: length [s] and output rate [Hz]; 1 / (dt_sim_s fs_hz) an integer.
        noise_bpm: white Gaussian noise on H [bpm].
        beats, ectopic_rate, beat_jitter_s: beat-quantised H, a fraction of ectopic beats and
            the beat-time jitter [s] (:func:`corrupt`).
        dt_sim_s: simulation step [s] (classical RK4).
        s_band: the truth's s = T_p stays inside this band (A_stab's default eps_sat is 0.01).
        P_floor_mmHg: the truth's P stays at or above this [mmHg]: the OCP's default boundary
            condition P >= P_min (60), which a truth below it would violate (a mismatch
            draw of seed 640 reached 56 mmHg, and its OCP estimate, true parameters given,
            failed its acceptance check with P_min active). None: no floor.
        max_draws: redraws allowed to stay inside the band.
    """

    name = "scenario"
    summary = ""
    duration_s: float = 600.0
    fs_hz: float = 5.0
    noise_bpm: float = 1.0
    beats: bool = False
    ectopic_rate: float = 0.0
    beat_jitter_s: float = 0.0
    dt_sim_s: float = 0.01
    s_band: tuple[float, float] = (0.05, 0.95)
    P_floor_mmHg: float | None = 60.0
    max_draws: int = 20

    def __post_init__(self):
        keep = self.dt_sim_s * self.fs_hz
        if self.duration_s < 60 or self.fs_hz <= 0 or abs(1 / keep - round(1 / keep)) > 1e-9:
            raise ValueError(f"{self.name}: need duration >= 60 s and an output rate that "
                             f"divides 1/dt_sim ({1 / self.dt_sim_s:g} Hz); got "
                             f"fs={self.fs_hz:g} Hz, duration={self.duration_s:g} s")
        if self.noise_bpm < 0 or not 0 <= self.ectopic_rate < 0.5:
            raise ValueError(f"{self.name}: need noise_bpm >= 0 and 0 <= ectopic_rate < 0.5")

    # --- what a scenario defines
    def draw_setpoint(self, rng, t: np.ndarray) -> tuple[np.ndarray, dict]:
        """P_sp [mmHg] on the simulation grid ``t`` [s] and a description of the draw."""
        raise NotImplementedError

    def draw_params(self, rng, nominal: Parameters) -> Parameters:
        """The parameters a recording is simulated with (nominal unless overridden)."""
        return nominal

    # --- shared machinery
    def corruption(self) -> SyntheticConfig:
        return SyntheticConfig(duration_s=self.duration_s, dt_sim_s=self.dt_sim_s,
                               fs_hz=self.fs_hz, noise_bpm=self.noise_bpm, beats=self.beats,
                               ectopic_rate=self.ectopic_rate,
                               beat_jitter_s=self.beat_jitter_s)

    def to_dict(self) -> dict:
        return {"scenario": self.name, **asdict(self)}

    def _draw(self, rng, t_fine, nominal):
        for attempt in range(self.max_draws):
            Psp, desc = self.draw_setpoint(rng, t_fine)
            p = self.draw_params(rng, nominal)
            if self._inside_band(t_fine, Psp, p, nominal):
                return Psp, p, {**desc, "draws": attempt + 1}
        raise RuntimeError(f"{self.name}: no draw inside the band in {self.max_draws} tries")

    def _inside_band(self, t, Psp, p, nominal) -> bool:
        """The truth's s inside ``s_band`` and its P above ``P_floor_mmHg``, checked on a
        0.05 s simulation (cheap)."""
        step = max(1, round(0.05 / self.dt_sim_s))
        traj = simulate(t[::step], Psp[::step], p, x0=_equilibrium(p, Psp[0]))
        above = self.P_floor_mmHg is None or float(traj.P.min()) >= self.P_floor_mmHg
        return above and self._s_ok(traj.P, traj.Psp, p) and self._nominal_ok(traj, nominal)

    def _nominal_ok(self, traj, nominal: Parameters) -> bool:
        return True

    def _s_ok(self, P, Psp, p) -> bool:
        from baroinv.baroreflex.model.equations import baroreflex_activation

        s = baroreflex_activation(P, Psp, p)
        return bool(self.s_band[0] <= s.min() and s.max() <= self.s_band[1])

    def recordings(self, n: int, seed: int = 0, params: Parameters | None = None,
                   progress=None) -> Iterator[Recording]:
        """Yield ``n`` recordings (t [s], H [bpm], P and Psp [mmHg]) of this scenario.

        Recording i depends only on (seed, i). ``params`` are the nominal parameters;
        ``progress`` an optional callable receiving the recordings done (fractions).
        Metadata: the scenario, the set-point draw, the parameters simulated with
        (``true_params``), and the realised corruption's scales ``noise_realised_bpm`` and
        ``corruption_smooth_bpm`` (:func:`_corruption_scales`).
        """
        for first in range(0, n, 8):
            yield from self.generate_indices(range(first, min(n, first + 8)), seed, params,
                                             progress)

    def generate_indices(self, idx, seed: int = 0, params: Parameters | None = None,
                         progress=None) -> Iterator[Recording]:
        """The recordings with indices ``idx``, simulated together (vectorised)."""
        nominal = params or Parameters()
        cfg = self.corruption()
        t_fine = np.arange(0.0, self.duration_s + 0.5 * self.dt_sim_s, self.dt_sim_s)
        rngs = [np.random.default_rng([seed, i, _SCENARIO_IDS[self.name]]) for i in idx]
        draws = [self._draw(rng, t_fine, nominal) for rng in rngs]
        ps = [d[1] for d in draws]
        x0 = np.array([_equilibrium(p, d[0][0]) for p, d in zip(ps, draws, strict=True)])
        share = _BatchProgress(progress, len(idx))
        traj = simulate(t_fine, np.stack([d[0] for d in draws]), StackedParameters(ps),
                        x0=(x0[:, 0], x0[:, 1]), keep_every=cfg.keep_every, progress=share.step)
        for j, i in enumerate(idx):
            if not self._s_ok(traj.P[j], traj.Psp[j], ps[j]):
                raise RuntimeError(f"{self.name}: recording {i} left the band")
            H_true = hz_to_bpm(traj.H[j])
            H_meas, info = corrupt(traj.t, H_true, cfg, rngs[j], with_mask=True)
            clean = ~info.pop("ectopic_mask", np.zeros(H_true.size, bool))
            realised, smooth_part = _corruption_scales(H_meas - H_true, clean, cfg.fs_hz)
            yield Recording(
                traj.t - traj.t[0], H_meas, traj.P[j], traj.Psp[j],
                name=f"{self.name}_{seed}_{i:04d}",
                metadata={"scenario": self.name, "seed": seed, "index": i,
                          "noise_bpm": self.noise_bpm, "beats": self.beats,
                          "ectopic_rate": self.ectopic_rate, "setpoint": draws[j][2],
                          "true_params": ps[j].to_dict(), "noise_realised_bpm": realised,
                          "corruption_smooth_bpm": smooth_part,
                          **info})
        share.finish()


def _corruption_scales(err: np.ndarray, clean: np.ndarray, fs_hz: float) -> tuple[float, float]:
    """Scales [bpm] of a corruption ``err`` = H_measured - H_true on the ``clean`` samples
    (ectopic beats left out): (noise, smooth part).

    The noise is the part that is not a smooth function of time: 1.4826 MAD of err minus its
    local cubic fit over 2 s, divided by sqrt(1 - g_0) (exact for white noise). The smooth
    part (1.4826 MAD of that fit) is what beat formation adds as a distortion of the signal
    (60/RR averages H over the last beat: a lag); no estimator that sees H alone can tell it
    from physiology.
    """
    from scipy.signal import savgol_coeffs, savgol_filter

    window = max(7, int(round(2.0 * fs_hz)) | 1)
    fit = savgol_filter(err, window, 3)
    g0 = savgol_coeffs(window, 3)[window // 2]
    half = window // 2
    keep = clean.copy()
    keep[:half] = keep[err.size - half:] = False
    rough = (err - fit)[keep]

    def mad(x):
        return float(1.4826 * np.median(np.abs(x - np.median(x))))

    return mad(rough) / float(np.sqrt(1.0 - g0)), mad(fit[keep])


def _equilibrium(p: Parameters, Psp0: float) -> tuple[float, float]:
    from baroinv.baroreflex.model.equations import equilibrium

    return equilibrium(float(Psp0), p)


@dataclass(frozen=True)
class Slow(Scenario):
    """The paper's generator (top of this module): a baseline and three slow bumps, rises
    of 15-60 s (shrunk in proportion below 1000 s); 1 bpm white noise."""

    name = "slow"
    summary = "the paper's slow bumps, 1 bpm"

    def draw_setpoint(self, rng, t):
        desc = draw_envelope(rng, SyntheticConfig(duration_s=self.duration_s))
        return envelope(t, desc), desc


@dataclass(frozen=True)
class Fast(Scenario):
    """Fast set-point dynamics [mmHg]; 1 bpm white noise:

        baseline 85-105
        + set-point changes every 40-120 s of up to +-``step_mmhg`` (12; the level kept in
          75-125), each a C2 ramp with a rise of ``rise_s`` (2-10 s): posture, Valsalva,
          startle;
        + a Mayer-band component (0.05-0.15 Hz) of ``mayer_mmhg`` (2-5) amplitude;
        + a respiratory-band component (0.15-0.4 Hz) of ``resp_mmhg`` (1-3) amplitude;

    each oscillation two sinusoids in its band, slowly amplitude-modulated.
    """

    name = "fast"
    summary = "Mayer + respiratory bands, 2-10 s rises, 1 bpm"
    rise_s: tuple[float, float] = (2.0, 10.0)
    step_mmhg: float = 12.0
    step_every_s: tuple[float, float] = (40.0, 120.0)
    mayer_mmhg: tuple[float, float] = (2.0, 5.0)
    resp_mmhg: tuple[float, float] = (1.0, 3.0)

    def draw_setpoint(self, rng, t):
        base = rng.uniform(85.0, 105.0)
        times, rises, sizes, level = [], [], [], base
        at = rng.uniform(10.0, 40.0)
        while at < t[-1] - 15.0:
            target = float(np.clip(level + rng.uniform(-self.step_mmhg, self.step_mmhg),
                                   75.0, 125.0))
            times.append(float(at))
            rises.append(float(rng.uniform(*self.rise_s)))
            sizes.append(target - level)
            level = target
            at += rng.uniform(*self.step_every_s)
        mayer, m_desc = band_oscillation(t, rng, (0.05, 0.15), self.mayer_mmhg)
        resp, r_desc = band_oscillation(t, rng, (0.15, 0.4), self.resp_mmhg)
        Psp = base + smooth_steps(t, times, rises, sizes) + mayer + resp
        return Psp, {"baseline": base, "steps": {"t": times, "rise": rises, "size": sizes},
                     "mayer": m_desc, "respiratory": r_desc}


@dataclass(frozen=True)
class Beats(Slow):
    """The slow generator with heart rate formed from beat times (sample-and-hold of 60/RR),
    beat times jittered by 3 ms (an R-peak detector's timing error: about 0.5-1 bpm on
    60/RR) and 2 % ectopic beats (+-15-30 bpm for one RR interval); no white noise."""

    name = "beats"
    summary = "slow, beat-quantised, 3 ms jitter, 2 % ectopic"
    noise_bpm: float = 0.0
    beats: bool = True
    ectopic_rate: float = 0.02
    beat_jitter_s: float = 0.003


@dataclass(frozen=True)
class Noisy(Slow):
    """The slow generator with 3 bpm white noise."""

    name = "noisy"
    summary = "slow, 3 bpm"
    noise_bpm: float = 3.0


@dataclass(frozen=True)
class Mismatch(Slow):
    """The slow generator simulated with perturbed parameters: each of the ten parameters
    scaled by its own uniform factor in 1 +- ``spread`` (0.2). Draws whose D along the model
    curve falls below ``eps_deg`` + 0.1 (A_stab would cut into the truth) are redrawn. The
    true parameters are in each recording's metadata (``true_params``) and in the manifest,
    so a study can estimate once with nominal and once with the true parameters."""

    name = "mismatch"
    summary = "slow, parameters +-20 %, true ones in the manifest"
    spread: float = 0.2
    eps_deg: float = 1.9

    def draw_params(self, rng, nominal):
        from baroinv.baroreflex.model.left_inverse import D_range_on_curve

        names = list(Parameters.__dataclass_fields__)
        for _ in range(100):
            scale = rng.uniform(1 - self.spread, 1 + self.spread, size=len(names))
            p = Parameters(**{k: float(getattr(nominal, k) * f)
                              for k, f in zip(names, scale, strict=True)})
            if D_range_on_curve(p, 0.01)[0] >= self.eps_deg + 0.1:
                return p
        raise RuntimeError("mismatch: no admissible parameter draw in 100 tries")

    def _nominal_ok(self, traj, nominal):
        """Also explicable with nominal parameters: the quasi-static s of the true H under
        nominal parameters inside ``s_band`` (so a nominal estimate exists to be biased)."""
        from baroinv.baroreflex.model.left_inverse import Y_of, admissible_root

        s = admissible_root(Y_of(traj.H, 0.0, nominal), nominal)
        return bool(self.s_band[0] <= s.min() and s.max() <= self.s_band[1])


@dataclass(frozen=True)
class Mixed(Scenario):
    """A mixture, drawn per recording: slow or fast set-point dynamics (even odds), and
    either white noise of 0.5-3 bpm or beats (3 ms jitter) + 2 % ectopic + 0.5 bpm noise
    (even odds)."""

    name = "mixed"
    summary = "slow or fast, white noise or beats, per recording"

    def draw_setpoint(self, rng, t):
        fast = rng.random() < 0.5
        kind = Fast if fast else Slow
        Psp, desc = kind(duration_s=self.duration_s).draw_setpoint(rng, t)
        return Psp, {"dynamics": kind.name, **desc}

    def recordings(self, n, seed=0, params=None, progress=None):
        for i in range(n):  # the corruption is drawn per recording
            rng = np.random.default_rng([seed, i, _SCENARIO_IDS[self.name], 1])
            beats = bool(rng.random() < 0.5)
            noise = 0.5 if beats else float(rng.uniform(0.5, 3.0))
            one = replace(self, noise_bpm=noise, beats=beats,
                          ectopic_rate=0.02 if beats else 0.0,
                          beat_jitter_s=0.003 if beats else 0.0)
            for rec in one.generate_indices([i], seed, params):
                if progress is not None:
                    progress(1)
                yield rec


#: Every scenario by name (``baroinv simulate --scenario NAME``).
SCENARIOS: dict[str, type[Scenario]] = {c.name: c for c in (Slow, Fast, Beats, Noisy,
                                                            Mismatch, Mixed)}
_SCENARIO_IDS = {name: k + 1 for k, name in enumerate(SCENARIOS)}


def scenario(name: str, **options) -> Scenario:
    """The scenario called ``name`` with ``options`` (its dataclass fields) set."""
    try:
        cls = SCENARIOS[name]
    except KeyError:
        raise ValueError(f"unknown scenario {name!r}; choose one of {', '.join(SCENARIOS)}") \
            from None
    return cls(**options)
