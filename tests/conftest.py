import numpy as np
import pytest
from baroinv.baroreflex.data.paths import shared_data_dir
from baroinv.baroreflex.data.synthetic import SyntheticConfig, draw_envelope, envelope, generate
from baroinv.baroreflex.model.parameters import Parameters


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
def noisy_5hz():
    """12 recordings, 600 s at 5 Hz, 1 bpm white noise (the issue's benchmark set)."""
    return list(generate(12, seed=1, config=SyntheticConfig(duration_s=600, fs_hz=5,
                                                            noise_bpm=1.0)))


@pytest.fixture(scope="session")
def shared_data():
    path = shared_data_dir()
    if path is None:
        pytest.skip("../shared/data is absent (set BAROINV_SHARED_DATA to point at it)")
    return path
