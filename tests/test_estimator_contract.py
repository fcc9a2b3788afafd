"""Every registered method through the same checks (the idea of scikit-learn's
check_estimator): one call shape, one Estimate, the given margins honoured, files round-trip;
and one pipeline: the same estimate through ``compare``'s path, ``solve``'s path and
``baroinv.estimate``, with ``piisne`` meaning the same in all three."""

import json
from dataclasses import asdict

import numpy as np
import pytest
from baroinv.baroreflex.config import override
from baroinv.baroreflex.data.recording import read_recording_csv, write_recording_csv
from baroinv.baroreflex.data.synthetic import SyntheticConfig, generate
from baroinv.baroreflex.estimators import registry as methods
from baroinv.baroreflex.estimators.result import BAND_COLUMNS, Estimate, Flag, Status
from baroinv.baroreflex.estimators.smo import SMOGains, save_gains
from baroinv.baroreflex.model.left_inverse import Margins
from baroinv.baroreflex.run.estimate_files import read_estimate, save_estimate
from baroinv.baroreflex.run.pipeline import solve_file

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


# One pipeline: compare and solve give the same estimate

#: small trainings for the per-recording networks, the same table on every path
TABLES = {name: {"network": {"lbfgs_iterations": 5, "adam_epochs": 1}}
          for name in ("piisne_per_recording", "piisne_no_li")}


def same(name: str) -> dict:
    """The tolerance of "the same estimate": the CSV's 10 digits, and float32 rounding for the
    networks (PyTorch's sums depend on the thread count of the process that runs them)."""
    network = name.startswith("piisne")
    return {"rtol": 1e-6 if network else 1e-9, "atol": 1e-6 if network else 1e-9}


@pytest.fixture(scope="module")
def paths(tmp_path_factory):
    """One 90 s recording at 5 Hz on disk, and a gains file for the SMO (compare would
    otherwise calibrate gains jointly on its inputs, which solve does not)."""
    root = tmp_path_factory.mktemp("contract")
    rec = next(generate(1, seed=21, config=SyntheticConfig(duration_s=90, fs_hz=5,
                                                           noise_bpm=0.5)))
    rec.name = "rec"
    write_recording_csv(rec, root / "rec.csv")
    save_gains(str(root / "gains.json"), SMOGains(), {"note": "defaults"})
    return read_recording_csv(root / "rec.csv"), root  # what solve reads, to the last digit


@pytest.fixture(scope="module")
def compared(paths):
    from baroinv.comparisons.studies.benchmark import compare

    rec, root = paths
    res = compare([rec], root / "compare", methods=tuple(methods.names()),
                  gains=str(root / "gains.json"), jobs=0, progress=False, oracle=False,
                  tables=TABLES)
    return res, root / "compare" / "estimates"


@pytest.mark.parametrize("name", methods.names())
def test_compare_and_solve_give_the_same_estimate(name, paths, compared):
    rec, root = paths
    res, estimates = compared
    assert not [f for f in res["failures"] if f["task"].startswith(f"{name}/")]
    table = dict(TABLES.get(name, {}))
    for option, field in methods.get(name).file_options:
        if option == "gains":
            table[field] = str(root / "gains.json")
    out = root / "solve" / name
    task = solve_file(root / "rec.csv", name, out, {}, table, force=True, plot=False)
    assert task.status == "done", task.message
    a, b = read_estimate(estimates / name, "rec"), read_estimate(out, "rec")
    assert a.method == b.method == name and a.status == b.status
    for col in ("P", "Psp", "s", "H"):
        assert np.allclose(getattr(a, col), getattr(b, col), **same(name)), col
    assert np.array_equal(a.flags, b.flags)
    assert sorted(a.bands) == sorted(b.bands)


def test_piisne_in_compare_is_the_network_solve_uses(paths, compared):
    """``piisne`` is the shipped network everywhere; the per-recording protocol has its own
    name, trains on the first half, and moves every method's scoring after it."""
    import baroinv

    rec, _ = paths
    res, estimates = compared
    shipped = baroinv.estimate(rec, "piisne")
    assert np.allclose(read_estimate(estimates / "piisne", "rec").Psp, shipped.Psp,
                       **same("piisne"))
    assert "trained_on_s" not in shipped.extra
    trained = read_estimate(estimates / "piisne_per_recording", "rec")
    assert trained.extra["trained_on_s"][1] < rec.t[-1] / 2 + 1
    assert res["scored_on"].startswith("samples after")


def test_without_a_training_method_every_method_is_scored_on_the_whole_recording(paths,
                                                                                 compared):
    from baroinv.comparisons.studies.benchmark import _scores, _trained_until

    rec, _ = paths
    _, estimates = compared
    static = read_estimate(estimates / "static", "rec")
    assert _trained_until({("static", "rec"): static}) == {}
    whole, after = _scores(rec, static), _scores(rec, static, trained_until=rec.t[-1] / 2)
    assert whole["Psp_smape"] == pytest.approx(static.metrics["Psp"]["smape"], rel=1e-6)
    assert after["Psp_smape"] != whole["Psp_smape"]


def test_cli_compare_applies_the_method_tables_of_config(paths, tmp_path):
    from baroinv.cli import main

    rec, root = paths
    cfg = tmp_path / "c.toml"
    cfg.write_text("[static.preprocess]\nsavgol_window_s = 7.0\n"
                   "[static.window]\nadaptive = false\n")
    out = tmp_path / "out"
    assert main(["compare", str(root / "rec.csv"), "--out", str(out), "--methods", "static",
                 "--config", str(cfg), "--no-progress", "--no-oracle", "--jobs", "0"]) == 0
    est = read_estimate(out / "estimates" / "static", "rec")
    assert est.config["preprocess"]["savgol_window_s"] == 7.0
    assert main(["compare", str(root / "rec.csv"), "--out", str(tmp_path / "o2"),
                 "--methods", "statik", "--no-progress"]) == 1
