import math

import numpy as np
import pytest
import torch
from baroinv.baroreflex.data.synthetic import SyntheticConfig, generate
from baroinv.neural import losses as L
from baroinv.neural.checkpoint import CheckpointError, load_checkpoint
from baroinv.neural.estimator import PIISNE
from baroinv.neural.network import LAYERS, PIISNENet
from baroinv.neural.train import PIISNEConfig, TrainingCollapsed, adaptive_weight, total_loss


def sp(x):
    return math.log1p(math.exp(x))


def test_network_is_the_papers():
    net = PIISNENet()
    linears = [m for m in net.body if isinstance(m, torch.nn.Linear)]
    assert [m.in_features for m in linears] + [linears[-1].out_features] == list(LAYERS)
    assert all(isinstance(m, torch.nn.GELU) for m in net.body if not isinstance(m, torch.nn.Linear))
    assert isinstance(net.body[-1], torch.nn.Linear)  # linear output


def test_total_derivative_matches_finite_differences_of_the_network():
    torch.manual_seed(0)
    net = PIISNENet().double()
    x = torch.randn(50, 2, dtype=torch.float64)
    v = torch.randn(50, 2, dtype=torch.float64)
    out, dout = net.forward_with_tangent(x, v)
    h = 1e-6
    fd = (net(x + h * v) - net(x - h * v)) / (2 * h)
    assert torch.allclose(out, net(x), atol=1e-12)
    assert torch.max(torch.abs(dout - fd)) < 1e-8
    ref = torch.func.jvp(net, (x,), (v,))[1]
    assert torch.max(torch.abs(dout - ref)) < 1e-12


def test_loss_terms_against_hand_values(params):
    t = lambda *a: torch.tensor(a, dtype=torch.float64)  # noqa: E731
    assert L.loss_data(t(1.0, 2.0), t(0.0, 0.0)).item() == pytest.approx(5.0)
    assert L.loss_dyn(t(1.0), t(2.0), t(0.0), t(0.0)).item() == pytest.approx(5.0)
    Y = t(-2.0, 0.0)
    expected = (sp(-params.V_H + 2.0) + sp(-params.V_H)) / 2 + (sp(-2 - params.beta_H)
                                                                + sp(-params.beta_H)) / 2
    assert L.loss_inq(Y, params).item() == pytest.approx(expected)
    s = t(0.5, 0.999)
    b = math.log(0.99 / 0.01)
    expected = (sp(0 - b) ** 2 + sp(math.log(0.999 / 0.001) - b) ** 2) / 2
    assert L.loss_sat(s, 0.01, 1.0).item() == pytest.approx(expected)
    printed = (sp(0.5 - math.log(0.01 / 0.99)) ** 2 + sp(0.999 - math.log(0.01 / 0.99)) ** 2) / 2
    assert L.loss_sat(s, 0.01, 1.0, "printed").item() == pytest.approx(printed)
    assert L.loss_degen(t(2.0, -0.5), 1.0).item() == pytest.approx((sp(-1) ** 2 + sp(0.5) ** 2) / 2)
    assert L.loss_pressure_floor(t(50.0, 70.0), 60.0).item() == pytest.approx(
        (sp(10.0) ** 2 + sp(-10.0) ** 2) / 2)
    assert L.loss_pressure_floor(t(50.0), None).item() == 0.0


def test_adaptive_weight_balances_the_terms():
    terms = {k: torch.tensor(v) for k, v in
             {"data": 6.0, "dyn": 2.0, "ID": 1.0, "std": 0.0}.items()}
    assert adaptive_weight(terms).item() == pytest.approx(2.0)
    assert total_loss(terms, PIISNEConfig()).item() == pytest.approx(12.0)  # = 2 L_data


def test_physics_terms_vanish_on_a_model_trajectory(params, fine_trajectory):
    tr = fine_trajectory
    from baroinv.baroreflex.model.equations import rates

    dH, dP = rates(tr.H, tr.P, tr.Psp, params)
    T = lambda a: torch.tensor(a)  # noqa: E731
    ph = L.physics(T(60 * tr.H), T(tr.P), T(tr.Psp), T(60 * dH), params)
    assert torch.max(torch.abs(ph["fH_bpm"] - T(60 * dH))) < 1e-10
    assert torch.max(torch.abs(ph["fP"] - T(dP))) < 1e-10


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    recs = list(generate(2, seed=41, config=SyntheticConfig(duration_s=800, fs_hz=5,
                                                            noise_bpm=1.0)))
    cfg = PIISNEConfig(train_samples=3000, lbfgs_iterations=150)
    model = PIISNE(cfg).fit(recs[0], progress=False)
    path = tmp_path_factory.mktemp("ck") / "m.pt"
    model.save(path)
    return model, path, recs


@pytest.mark.slow
def test_training_reaches_the_physics_and_is_reproducible(trained):
    model, path, recs = trained
    held = recs[0].slice(3000, len(recs[0]))
    m = model.estimate(held).metrics
    print({k: round(v["smape"], 4) for k, v in m.items()})
    assert m["P"]["smape"] < 0.02 and m["Psp"]["smape"] < 0.03
    again = PIISNE(model.config).fit(recs[0], progress=False)
    a, b = model.predict_arrays(recs[1]), again.predict_arrays(recs[1])
    np.testing.assert_allclose(a["Psp"], b["Psp"], rtol=1e-5)


def test_checkpoint_round_trip_and_validation(trained, tmp_path):
    model, path, recs = trained
    loaded = PIISNE.load(path, device="cpu")
    a, b = model.predict_arrays(recs[1]), loaded.predict_arrays(recs[1])
    np.testing.assert_array_equal(a["P"], b["P"])
    assert loaded.config == model.config and loaded.params == model.params
    corrupt = tmp_path / "bad.pt"
    corrupt.write_bytes(path.read_bytes()[:1000])
    with pytest.raises(CheckpointError, match="not a readable checkpoint"):
        load_checkpoint(corrupt)
    other = tmp_path / "other.pt"
    torch.save({"format": "something-else"}, other)
    with pytest.raises(CheckpointError, match="not a baroinv PIISNE checkpoint"):
        load_checkpoint(other)
    blob = torch.load(path, weights_only=True)
    blob["layers"] = [2, 5, 3]
    torch.save(blob, other)
    with pytest.raises(CheckpointError, match="architecture"):
        load_checkpoint(other)
    with pytest.raises(CheckpointError, match="no such checkpoint"):
        load_checkpoint(tmp_path / "missing.pt")


def test_collapse_is_detected_not_saved(monkeypatch):
    rec = next(generate(1, seed=42, config=SyntheticConfig(duration_s=200, fs_hz=5,
                                                           noise_bpm=1.0)))
    # an overwhelming physics weight: the ODE residual alone is satisfied by a constant H_hat
    import baroinv.neural.train as train

    monkeypatch.setattr(train, "adaptive_weight", lambda terms: torch.tensor(1e8))
    with pytest.raises(TrainingCollapsed, match="collapsed") as info:
        PIISNE(PIISNEConfig(train_samples=500, lbfgs_iterations=50)).fit(rec, progress=False)
    assert info.value.info["history"]


def test_cli_train_and_solve(trained, tmp_path, capsys):
    from baroinv.baroreflex.data.recording import write_recording_csv

    from baroinv.cli import main

    _, path, recs = trained
    csv = tmp_path / "r.csv"
    write_recording_csv(recs[1], csv)
    out = tmp_path / "o"
    assert main(["solve", str(csv), "--method", "piisne", "--weights", str(path), "--out",
                 str(out), "--jobs", "0", "--no-progress"]) == 0
    assert (out / "r.json").exists()
    bad = tmp_path / "bad.pt"
    bad.write_text("not a model")
    assert main(["solve", str(csv), "--method", "piisne", "--weights", str(bad), "--out",
                 str(out)]) == 1
    assert "not a readable checkpoint" in capsys.readouterr().err


def test_device_choice(monkeypatch):
    from baroinv.neural.train import pick_device

    assert pick_device("cpu").type == "cpu"
    monkeypatch.setattr(torch.cuda, "is_available", lambda: False)
    assert pick_device("auto").type == "cpu"
    with pytest.raises(ValueError, match="no CUDA device"):
        pick_device("cuda")
    monkeypatch.setattr(torch.cuda, "is_available", lambda: True)
    assert pick_device("auto").type == "cuda" and pick_device("cuda").type == "cuda"
