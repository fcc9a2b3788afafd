"""Every registered method through the same checks (the idea of scikit-learn's
check_estimator): one call shape, one Estimate, the given margins honoured, files round-trip."""

import json
from dataclasses import asdict

import numpy as np
import pytest
from baroinv.baroreflex.config import override
from baroinv.baroreflex.data.synthetic import SyntheticConfig, generate
from baroinv.baroreflex.estimators import registry as methods
from baroinv.baroreflex.estimators.result import BAND_COLUMNS, Estimate, Flag, Status
from baroinv.baroreflex.model.left_inverse import Margins
from baroinv.baroreflex.run.estimate_files import read_estimate, save_estimate

MARGINS = Margins(eps_sat=0.05, eps_deg=1.95)  # not the defaults


@pytest.fixture(scope="module")
def recording():
    cfg = SyntheticConfig(duration_s=150, fs_hz=5, noise_bpm=0.5)  # the checks need no more
    return next(generate(1, seed=11, config=cfg))


@pytest.fixture(scope="module")
def configs(recording, tmp_path_factory):
    """A config per registered method, with MARGINS; PIISNE gets a small trained checkpoint."""
    out = {}
    for m in methods.all_methods():
        cfg = m.default_config()
        if m.name == "piisne":
            from baroinv.neural.estimator import PIISNE
            from baroinv.neural.train import PIISNEConfig

            path = tmp_path_factory.mktemp("piisne") / "model.pt"
            model = PIISNE(PIISNEConfig(train_samples=1000, lbfgs_iterations=60))
            model.fit(recording, progress=False).save(path)
            cfg = override(cfg, weights=str(path))
        out[m.name] = override(cfg, margins=MARGINS)
    return out


@pytest.mark.parametrize("name", methods.names())
def test_method_contract(name, recording, configs, tmp_path):
    method = methods.get(name)
    est = method.estimate(recording, params=None, config=configs[name])
    assert isinstance(est, Estimate) and est.method == name
    assert isinstance(est.status, Status) and est.status != Status.FAILED, est.message
    n = est.t.size
    assert n > 100 and np.all(np.diff(est.t) > 0)
    for col in ("H", "P", "Psp", "s", "Y", "D"):
        assert getattr(est, col).shape == (n,) and np.all(np.isfinite(getattr(est, col))), col
    flags = np.asarray(est.flags)
    assert flags.dtype.kind == "i" and not np.any(flags & ~int(Flag(sum(Flag))))
    # the given margins: reported, and every sample outside them is flagged
    assert est.admissibility["margins"] == asdict(MARGINS)
    outside = (est.s < MARGINS.eps_sat) | (est.s > 1 - MARGINS.eps_sat) | (est.D < MARGINS.eps_deg)
    assert np.all(est.flagged(Flag.OUTSIDE_A_STAB)[outside])
    if est.flagged(Flag.OUTSIDE_A_STAB | Flag.OUTSIDE_CLI).any():
        assert est.status == Status.FLAGGED
    # scored against the truth, and better than a constant
    for var in ("H", "P", "Psp"):
        assert np.isfinite(est.metrics[var]["smape"]), var
    assert est.metrics["Psp"]["smape"] < est.metrics["Psp"]["constant_smape"]
    # files round-trip, JSON is plain JSON
    csv_path, json_path = save_estimate(est, tmp_path, "rec")
    diag = json.loads(json_path.read_text())
    assert diag["method"] == name and diag["status"] == est.status.value
    back = read_estimate(tmp_path, "rec")
    assert back.status == est.status and np.allclose(back.Psp, est.Psp, rtol=1e-9)
    frame = est.to_frame()
    bands = [c for c in BAND_COLUMNS if c in est.bands]  # the optional credible band
    assert list(frame.columns) == ["H", "P", "Psp", "s", "Y", "D", "flags", *bands]
    assert len(frame) == n
    if bands:
        assert np.all(est.bands["Psp_lo"] <= est.Psp) and np.all(est.Psp <= est.bands["Psp_hi"])
        assert np.allclose(back.bands["Psp_hi"], est.bands["Psp_hi"], rtol=1e-9)


def test_a_custom_method_joins_the_registry(recording):
    m = methods.Method("algebraic_copy", "baroinv.baroreflex.estimators.algebraic:estimate",
                       "baroinv.baroreflex.estimators.algebraic:AlgebraicConfig", "algebraic_copy",
                       "the algebraic inverse under another name")
    methods.register(m)
    try:
        assert "algebraic_copy" in methods.names()
        with pytest.raises(ValueError, match="already registered"):
            methods.register(m)
        est = methods.get("algebraic_copy").estimate(recording)
        assert est.ok
    finally:
        methods.unregister("algebraic_copy")
    with pytest.raises(ValueError, match="unknown method 'algebraic_copy'"):
        methods.get("algebraic_copy")
