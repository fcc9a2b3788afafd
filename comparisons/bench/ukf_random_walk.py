"""The UKF's cross-validated random-walk intensity where P_sp *is* a random walk.

    python -m baroinv.comparisons.bench.ukf_random_walk [--q 0.25,0.5,1,2,4,8] [--seeds 1,2,3]
                                                        [--duration 300]

For each true intensity q_true [mmHg^2/s] and seed, P_sp is the filter's own random walk,
the heart rate is simulated from it (5 Hz, 1 bpm white noise), and the UKF chooses q by
cross-validation. Prints q_chosen / q_true per run and its geometric mean and worst factor
per q_true. ``tests/test_static_ukf.py`` pins one of these runs (q_true 0.5, seed 1) to within
a factor 2; this sweep is the wider evidence.
"""

from __future__ import annotations

import argparse

import numpy as np
from baroinv.baroreflex.data.recording import Recording
from baroinv.baroreflex.estimators.ukf import UKFConfig
from baroinv.baroreflex.model.parameters import Parameters
from baroinv.baroreflex.model.simulate import simulate
from baroinv.baroreflex.run.pipeline import estimate_recording


def estimate(recording, params=None, config=None):
    """The ukf estimate through the pipeline every command uses."""
    return estimate_recording(recording, "ukf", params=params, config=config)


def random_walk_recording(q_true: float, seed: int, duration_s: float = 300.0,
                          params: Parameters | None = None) -> Recording:
    """A 5 Hz recording (1 bpm white noise) whose P_sp [mmHg] is a random walk of intensity
    ``q_true`` [mmHg^2/s] from 95 mmHg, simulated on a 10 ms grid."""
    p = params or Parameters()
    rng = np.random.default_rng([seed, int(10 * q_true)])
    t = np.arange(0.0, duration_s + 1e-9, 0.01)
    Psp = 95.0 + np.cumsum(rng.normal(0.0, np.sqrt(q_true * 0.01), t.size))
    traj = simulate(t, Psp, p, keep_every=20)
    H = 60.0 * traj.H + rng.normal(0.0, 1.0, traj.t.size)
    return Recording(traj.t, H, traj.P, traj.Psp, name=f"walk_q{q_true:g}_{seed}")


def chosen_q(rec: Recording, params: Parameters | None = None) -> float:
    """The cross-validated q_Psp [mmHg^2/s] the UKF picks on ``rec``."""
    est = estimate(rec, params or Parameters(), config=UKFConfig(q_rule="cross_validation"))
    return float(est.extra["q_Psp"])


def _floats(text: str) -> list[float]:
    return [float(x) for x in text.split(",") if x.strip()]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--q", default="0.25,0.5,1,2,4,8", help="true intensities [mmHg^2/s]")
    ap.add_argument("--seeds", default="1,2,3")
    ap.add_argument("--duration", type=float, default=300.0, help="recording length [s]")
    args = ap.parse_args(argv)
    seeds = [int(s) for s in _floats(args.seeds)]
    print(f"{'q_true':>8} {'seed':>5} {'q_chosen':>10} {'ratio':>7}")
    for q_true in _floats(args.q):
        ratios = []
        for seed in seeds:
            q = chosen_q(random_walk_recording(q_true, seed, args.duration))
            ratios.append(q / q_true)
            print(f"{q_true:8g} {seed:5d} {q:10.3f} {q / q_true:7.2f}")
        logs = np.log(ratios)
        print(f"{q_true:8g}   all geometric mean {np.exp(logs.mean()):.2f}, "
              f"worst factor {np.exp(np.abs(logs).max()):.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
