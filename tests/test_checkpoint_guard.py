"""Unusable checkpoints are refused; a non-finite estimate is never scored."""

import numpy as np
import pytest
import torch
from baroinv.baroreflex.data.recording import Recording, write_recording_csv
from baroinv.baroreflex.estimators.metrics import score, smape
from baroinv.baroreflex.estimators.result import (
    STATUS_FAILED,
    STATUS_SUCCESS,
    Estimate,
    fail_if_not_finite,
)
from baroinv.baroreflex.model.parameters import Parameters
from baroinv.neural.checkpoint import CheckpointError, load_checkpoint, save_checkpoint
from baroinv.neural.inputs import Normalisation
from baroinv.neural.network import PIISNENet
from baroinv.neural.train import PIISNEConfig

from baroinv.cli import main


def _checkpoint(path, nan_weights=False, config=True):
    torch.manual_seed(0)
    net = PIISNENet()
    if nan_weights:
        with torch.no_grad():
            next(net.parameters()).fill_(float("nan"))
    save_checkpoint(path, net, Normalisation(75.0, 5.0, 0.0, 100.0), Parameters(),
                    PIISNEConfig().to_dict() if config else None, {})
    return path


def test_a_valid_checkpoint_loads(tmp_path):
    assert load_checkpoint(_checkpoint(tmp_path / "ok.pt"))["net"] is not None


def test_nan_weights_are_refused(tmp_path):
    with pytest.raises(CheckpointError, match="not finite"):
        load_checkpoint(_checkpoint(tmp_path / "nan.pt", nan_weights=True))


def test_a_checkpoint_without_config_is_refused(tmp_path):
    path = _checkpoint(tmp_path / "nocfg.pt", config=False)
    blob = torch.load(path, weights_only=True)
    del blob["config"]
    torch.save(blob, path)
    with pytest.raises(CheckpointError, match="holds no training config"):
        load_checkpoint(path)


@pytest.mark.parametrize("kind", ["nan", "nocfg", "garbage"])
def test_solve_and_compare_with_a_bad_checkpoint_write_nothing(tmp_path, capsys, kind):
    path = tmp_path / "m.pt"
    if kind == "garbage":
        path.write_bytes(b"not a checkpoint")
    else:
        _checkpoint(path, nan_weights=kind == "nan", config=kind != "nocfg")
    rec = tmp_path / "r.csv"
    t = np.arange(400) * 0.2
    write_recording_csv(Recording(t, 75 + 3 * np.sin(t / 5), name="r"), rec)
    for argv in (["solve", str(rec), "--method", "piisne"],
                 ["compare", str(rec), "--methods", "algebraic,piisne", "--no-progress"]):
        out = tmp_path / argv[0]
        assert main([*argv, "--weights", str(path), "--out", str(out)]) == 1
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and str(path) in err[0], err
        assert not [p for p in out.rglob("*") if not p.name.startswith(".")]


def test_an_all_nan_estimate_is_not_scored_as_perfect():
    truth = np.linspace(80, 100, 50)
    assert np.isnan(smape(truth, np.full(50, np.nan)))
    scores = score(np.arange(50.0), truth, np.full(50, np.nan))
    assert np.isnan(scores["smape"]) and np.isnan(scores["nrmse"]) and "error" in scores
    n = 30
    est = Estimate(*(np.zeros(n) for _ in range(2)), np.full(n, np.nan), np.full(n, np.nan),
                   *(np.zeros(n) for _ in range(3)), np.zeros(n, int), method="piisne",
                   status=STATUS_SUCCESS, message="ok", metrics={"P": {"smape": 0.0}})
    fail_if_not_finite(est)
    assert est.status == STATUS_FAILED and est.metrics == {} and "not finite" in est.message
