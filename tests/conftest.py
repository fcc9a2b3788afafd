import copy

import numpy as np
import pytest
from baroinv.baroreflex.data.paths import shared_data_dir
from baroinv.baroreflex.data.synthetic import (
    SyntheticConfig,
    draw_envelope,
    envelope,
    generate,
    scenario,
)
from baroinv.baroreflex.model.parameters import Parameters


class RecordingBank:
    """Simulated recordings made once per test run and shared by every test that asks for the
    same ones. Each call hands out fresh copies, so a test may change what it gets.

    Recording i depends only on (seed, i) (``tests/test_scenarios.py``,
    ``tests/test_synthetic.py``), so the first n of a larger set are the n asked for.
    """

    def __init__(self):
        self._made: dict[tuple, list] = {}

    def scenario(self, name: str, n: int = 1, seed: int = 0, **options) -> list:
        """``list(scenario(name, **options).recordings(n, seed))``."""
        key = ("scenario", name, seed, tuple(sorted(options.items())))
        if len(self._made.get(key, ())) < n:
            self._made[key] = list(scenario(name, **options).recordings(n, seed))
        return copy.deepcopy(self._made[key][:n])

    def generated(self, n: int = 1, seed: int = 0, **config) -> list:
        """``list(generate(n, seed, config=SyntheticConfig(**config)))``."""
        key = ("generate", seed, tuple(sorted(config.items())))
        if len(self._made.get(key, ())) < n:
            self._made[key] = list(generate(n, seed=seed, config=SyntheticConfig(**config)))
        return copy.deepcopy(self._made[key][:n])


@pytest.fixture(scope="session")
def bank():
    """The run's :class:`RecordingBank`."""
    return RecordingBank()


@pytest.fixture(scope="session")
def params():
    return Parameters()


@pytest.fixture(scope="session")
def fine_trajectory(params):
    """A 300 s noise-free trajectory on the paper's 5 ms grid (t, Psp, Trajectory)."""
    from baroinv.baroreflex.model.simulate import simulate

    cfg = SyntheticConfig(duration_s=300.0)
    desc = draw_envelope(np.random.default_rng(5), cfg)
    t = np.arange(0.0, 300.0 + 1e-9, 0.005)
    return simulate(t, envelope(t, desc), params)


@pytest.fixture(scope="session")
def noisy_5hz(bank):
    """The first 4 of the issue's benchmark set (600 s at 5 Hz, 1 bpm white noise, seed 1);
    ``python -m baroinv.comparisons.bench.algebraic`` scores all 12."""
    return bank.generated(4, seed=1, duration_s=600, fs_hz=5, noise_bpm=1.0)


@pytest.fixture(scope="session")
def shared_data():
    path = shared_data_dir()
    if path is None:
        pytest.skip("../shared/data is absent (set BAROINV_SHARED_DATA to point at it)")
    return path
