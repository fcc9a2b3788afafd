"""Amortized (windowed) PIISNE: derivatives, backbone, prior, checkpoint, training, solve."""

import numpy as np
import pytest
import torch
from baroinv.baroreflex.model.equations import equilibrium
from baroinv.baroreflex.model.parameters import Parameters
from baroinv.neural.amortized import AmortizedPIISNE
from baroinv.neural.amortized_checkpoint import load_amortized, shipped_weights
from baroinv.neural.checkpoint import CheckpointError, checkpoint_kind, load_checkpoint
from baroinv.neural.context import FLOOR_BPM, N_CONTEXT, band_rms, context_features, residual_lag1
from baroinv.neural.prior import ParameterPrior
from baroinv.neural.quasi_static import quasi_static
from baroinv.neural.windowed import TorchParams, WindowedNet, features_with_tangent, to_physical
from baroinv.neural.windowed_data import DataConfig, simulate_training_set
from baroinv.neural.windowed_train import (
    AmortizedConfig,
    loss_terms,
    to_tensors,
    total_loss,
    train_amortized,
)


def _random_net(causal, seed=0):
    torch.manual_seed(seed)
    net = WindowedNet(width=8, dilations=(1, 2, 4), causal=causal).double()
    with torch.no_grad():  # the head and FiLM start at zero: give them weights to test
        for m in (net.head, net.film):
            m.weight.normal_(0.0, 0.3)
            m.bias.normal_(0.0, 0.1)
    return net


def _heart_rate(t):
    """An analytic heart rate [bpm] and its derivative [bpm/s]."""
    return (100 + 8 * np.sin(0.3 * t) + 3 * np.sin(1.1 * t + 0.4),
            2.4 * np.cos(0.3 * t) + 3.3 * np.cos(1.1 * t + 0.4))


@pytest.mark.parametrize("causal", [False, True])
def test_total_derivatives_along_the_window_match_finite_differences(causal):
    net, p = _random_net(causal), Parameters(H0_bpm=95.0, V_H=1.3)
    tp = TorchParams.of([p], dtype=torch.float64)
    theta = torch.tensor(ParameterPrior().normalise(p)[None])
    dt, delta = 0.2, 1e-4
    t = np.arange(0.0, 40.0, dt)

    def outputs(shift):
        H, dH = (torch.tensor(a[None]) for a in _heart_rate(t + shift))
        x, dx = features_with_tangent(H, dH, tp)
        o, do = net.forward_with_tangent(net.pad(x), net.pad(dx), theta)
        return to_physical(o, do, x, dx)

    with torch.no_grad():
        base, plus, minus = outputs(0.0), outputs(delta), outputs(-delta)
    inner = slice(20, -20)  # away from the replicated edges, where the input is padded
    for k in ("H", "P", "Psp"):
        fd = (plus[k] - minus[k]) / (2 * delta)
        np.testing.assert_allclose(base["d" + k][0, inner].numpy(), fd[0, inner].numpy(),
                                   rtol=1e-6, atol=1e-7)
        assert float(torch.abs(base["d" + k][0, inner]).max()) > 0.1  # not trivially zero
    # forward() is forward_with_tangent() without the tangent
    H, dH = (torch.tensor(a[None]) for a in _heart_rate(t))
    x, dx = features_with_tangent(H, dH, tp)
    torch.testing.assert_close(net(net.pad(x), theta),
                               net.forward_with_tangent(net.pad(x), net.pad(dx), theta)[0])


def test_causal_outputs_do_not_see_the_future():
    net = _random_net(True)
    x = torch.randn(1, 4, 80, dtype=torch.float64)
    theta = torch.zeros(1, 10, dtype=torch.float64)
    y = net(net.pad(x), theta)
    x2 = x.clone()
    x2[..., 50:] += 1.0
    y2 = net(net.pad(x2), theta)
    torch.testing.assert_close(y[..., :50], y2[..., :50])
    assert not torch.allclose(y[..., 50:], y2[..., 50:])


@pytest.mark.parametrize("Psp", [70.0, 100.0, 130.0])
def test_quasi_static_inverts_equilibria_exactly(Psp):
    for p in (Parameters(), Parameters(H0_bpm=88.0, DeltaV=62.0, delta_H=1.5)):
        H, P = equilibrium(Psp, p)
        s, P_hat, Psp_hat = quasi_static(np.array([H]), p)
        assert abs(P_hat[0] - P) < 1e-8 and abs(Psp_hat[0] - Psp) < 1e-8


def test_prior_refuses_parameters_outside_it():
    prior = ParameterPrior()
    prior.check(Parameters(H0_bpm=88.0, DeltaV=62.0, delta_H=1.5))
    with pytest.raises(ValueError, match="H0_bpm = 140 outside the training range"):
        prior.check(Parameters(H0_bpm=140.0))
    rng = np.random.default_rng(0)
    draws = [prior.draw(rng) for _ in range(20)]
    assert all(not prior.violations(p) for p in draws)
    assert np.all(np.abs([prior.normalise(p) for p in draws]) <= 1.0)


def test_band_rms_of_sinusoids_by_parseval():
    dt = 0.2
    t = np.arange(0.0, 600.0, dt)  # whole periods of both tones
    x = 3.0 * np.sin(2 * np.pi * 0.1 * t) + 1.5 * np.cos(2 * np.pi * 0.25 * t) + 0.01 * t
    # the trend fit takes a sliver of the sine (its projection on t): 2e-4 here
    assert band_rms(x, dt, (0.04, 0.15)) == pytest.approx(3.0 / np.sqrt(2), rel=1e-3)
    assert band_rms(x, dt, (0.15, 0.5)) == pytest.approx(1.5 / np.sqrt(2), rel=1e-3)
    assert band_rms(x, dt, (0.3, 2.5)) < 5e-3


@pytest.mark.parametrize("sigma", [0.5, 1.0, 3.0])
def test_context_sees_the_noise_level_and_the_band_power(sigma):
    dt, rng = 0.2, np.random.default_rng(5)
    t = np.arange(0.0, 600.0, dt)
    clean = 100.0 + 4.0 * np.sin(2 * np.pi * 0.1 * t)
    c = context_features(clean + sigma * rng.standard_normal(t.size), clean, dt)
    assert np.exp(2 * c[0]) == pytest.approx(sigma, rel=0.15)
    assert np.exp(2 * c[1]) == pytest.approx(4.0 / np.sqrt(2), rel=1e-3)
    assert c[2] == pytest.approx(np.log(FLOOR_BPM) / 2)  # nothing in the band: the floor
    assert -0.4 < c[3] < -0.15  # white noise: the local cubic's residual anticorrelates


def test_noise_color_tells_beat_held_heart_rate_from_white_noise(bank):
    dt = 0.2
    beats = bank.scenario("beats", 1, seed=2, duration_s=300.0)[0]
    white = bank.scenario("slow", 1, seed=2, duration_s=300.0)[0]
    assert residual_lag1(beats.H, dt) > 0.05 > -0.15 > residual_lag1(white.H, dt)


def _tiny_config(**changes):
    data = DataConfig(n_recordings=8, duration_s=120.0, batch=8)
    return AmortizedConfig(**{"data": data, "n_validation": 4, "width": 8,
                              "dilations": (1, 2, 4), "steps": 60, "batch_size": 4,
                              "crop": 128, "lr": 3e-3, "eval_every": 20, "device": "cpu",
                              "threads": 1, "keep_best": False, **changes})


@pytest.fixture(scope="module")
def tiny_run():
    cfg = _tiny_config()
    ts = simulate_training_set(cfg.data, cfg.seed)
    net, info = train_amortized(cfg, progress=False, training_set=ts)
    return AmortizedPIISNE(net, cfg.data.prior, cfg.to_dict(), info), ts


@pytest.fixture(scope="module")
def tiny(tiny_run):
    return tiny_run[0]


def _training_loss(net, ts, cfg):
    data = to_tensors(ts, net, cfg.data.prior, "cpu")
    with torch.no_grad():
        return float(total_loss(loss_terms(net, data.x, data.dx, data.theta, data.values,
                                           data.H, data.P, data.Psp, cfg.margins), cfg))


def test_a_tiny_training_run_lowers_the_loss(tiny_run):
    model, ts = tiny_run
    cfg = _tiny_config()
    untrained = WindowedNet(cfg.width, cfg.dilations)  # zero head: the backbone's outputs
    before, after = _training_loss(untrained, ts, cfg), _training_loss(model.net, ts, cfg)
    assert after < 0.8 * before
    hist = model.info["history"]
    assert hist[0]["step"] == 0 and hist[-1]["step"] == cfg.steps


def test_checkpoint_round_trip_and_refusals(tiny, tmp_path):
    from baroinv.baroreflex.data.synthetic import scenario

    path = tmp_path / "a.pt"
    tiny.save(path)
    assert checkpoint_kind(path) == "amortized"
    loaded = AmortizedPIISNE.load(path, device="cpu")
    rec = next(scenario("fast", duration_s=120.0).recordings(1, seed=3))
    p = Parameters(H0_bpm=95.0)
    a, b = tiny.predict_arrays(rec, p), loaded.predict_arrays(rec, p)
    np.testing.assert_array_equal(a["Psp"], b["Psp"])
    assert loaded.prior == tiny.prior
    assert loaded.net.n_context == tiny.net.n_context == N_CONTEXT
    with pytest.raises(CheckpointError, match="amortized PIISNE checkpoint, not a faithful"):
        load_checkpoint(path)
    bad = tmp_path / "bad.pt"
    bad.write_bytes(path.read_bytes()[:500])
    with pytest.raises(CheckpointError, match="not a readable checkpoint"):
        load_amortized(bad)
    blob = torch.load(path, weights_only=True)
    blob["architecture"]["width"] = 16
    torch.save(blob, bad)
    with pytest.raises(CheckpointError, match="mismatched contents"):
        load_amortized(bad)
    blob = torch.load(path, weights_only=True)
    blob["version"] = 99
    torch.save(blob, bad)
    with pytest.raises(CheckpointError, match="version 99"):
        load_amortized(bad)
    blob.pop("kind")
    torch.save(blob, bad)
    with pytest.raises(CheckpointError, match="faithful"):
        load_amortized(bad)
    est = loaded.estimate(rec, Parameters(DeltaV=80.0))  # a FAILED estimate, as elsewhere
    assert est.status == "failed"
    assert "outside the amortized network's training prior" in est.message


def test_a_recording_outside_the_training_context_is_flagged(tiny):
    from baroinv.baroreflex.data.recording import Recording
    from baroinv.baroreflex.data.synthetic import scenario
    from baroinv.baroreflex.estimators.result import Status

    rec = next(scenario("slow", duration_s=120.0).recordings(1, seed=6))
    rng = np.random.default_rng(0)
    noisy = Recording(rec.t, rec.H + 12.0 * rng.standard_normal(rec.t.size), name="noisy")
    est = tiny.estimate(noisy)
    assert "noise" in est.message and "outside the training range" in est.message
    assert est.status == Status.FLAGGED
    assert est.extra["context"]["noise_bpm"] == pytest.approx(12.0, rel=0.15)
    assert not tiny.context_outside_training(tiny.info["context_range"]["low"])


@pytest.mark.skipif(not shipped_weights().is_file(), reason="no shipped amortized weights")
def test_solve_without_weights_uses_the_shipped_network(tmp_path, capsys):
    from baroinv.baroreflex.data.recording import write_recording_csv
    from baroinv.baroreflex.data.synthetic import scenario

    from baroinv.cli import main

    assert checkpoint_kind(shipped_weights()) == "amortized"
    assert shipped_weights().stat().st_size <= 5 * 2**20
    rec = next(scenario("fast", duration_s=120.0).recordings(1, seed=4))
    csv = tmp_path / "r.csv"
    write_recording_csv(rec, csv)
    out = tmp_path / "o"
    assert main(["solve", str(csv), "--method", "piisne", "--out", str(out), "--jobs", "0",
                 "--no-progress"]) == 0  # in process: no worker re-importing torch
    import json

    diag = json.loads((out / "r.json").read_text())
    assert diag["kind"] == "amortized" and diag["metrics"]["Psp"]["smape"] < 0.03
    cfg = tmp_path / "c.toml"
    cfg.write_text("[params]\nH0_bpm = 150.0\n")
    assert main(["solve", str(csv), "--method", "piisne", "--config", str(cfg), "--out",
                 str(tmp_path / "o2"), "--no-progress"]) == 1
    assert "outside the amortized network's training prior" in capsys.readouterr().err
