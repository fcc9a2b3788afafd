import json

import numpy as np
import pytest
from baroinv.baroreflex.estimators import smo
from baroinv.comparisons.studies.benchmark import compare


@pytest.fixture(scope="module")
def recs(bank):
    # two recordings of 120 s: compare's files, the SMO calibration and the resume need no
    # more (the SMO search and the figures cost in proportion to the recordings' length)
    return bank.generated(2, seed=71, duration_s=120, fs_hz=5, noise_bpm=1.0)


def test_observer_with_zero_injection_is_the_model(params):
    """k = 0: the observer is an open-loop simulation from its initial state."""
    from baroinv.baroreflex.model.simulate import simulate

    t = np.arange(0.0, 30.0, 0.2)
    H = np.full((1, t.size), 80.0)
    zero = np.array([[0.0, 0.0, 0.0, 1.0]])
    errors = []
    for sub in (10, 20, 40):
        Hh, Ph, Uh = smo.run_observer(t, H, zero, params, substeps=sub)
        assert np.all(Uh == 100.0)
        tf = np.arange(0.0, t[-1] + 1e-9, 0.005)
        ref = simulate(tf, np.full(tf.size, 100.0), params, x0=(Hh[0, 0, 0] / 60, Ph[0, 0, 0]))
        errors.append(np.max(np.abs(Ph[0, 0] - ref.P[::40])))
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    assert np.all((ratios > 1.8) & (ratios < 2.2)), ratios  # explicit Euler: first order


def test_observer_tracks_heart_rate_and_gains_file_round_trips(recs, tmp_path):
    gains, info = smo.calibrate_gains(recs, maxiter=4, popsize=6)
    assert all(lo <= v <= hi for v, (lo, hi) in zip(
        (gains.k_H, gains.k_P, gains.k_Psp, gains.phi_bpm), smo.BOUNDS.values(), strict=True))
    est = smo.estimate(recs[0], config=gains)
    assert est.metrics["H"]["nrmse"] < 0.5 * est.metrics["H"]["constant_nrmse"]
    path = tmp_path / "g.json"
    smo.save_gains(path, gains, info)
    assert smo.load_gains(path) == gains
    assert json.loads(path.read_text())["recordings"] == [r.name for r in recs]


@pytest.mark.slow
def test_compare_writes_every_file(recs, tmp_path):
    # jobs=0: in this process (worker processes are tests/test_batch_*.py's subject)
    res = compare(recs, tmp_path, methods=("algebraic", "smo", "piisne_amortized"), jobs=0,
                  progress=False)
    for name in ("metrics.csv", "metrics.json", "report.md", "errors_nrmse.png",
                 "accuracy_vs_compute.png", "smo_gains.json"):
        assert (tmp_path / name).exists(), name
    report = (tmp_path / "report.md").read_text()
    assert "| algebraic |" in report and "| paper PIISNE (Table 3) |" in report
    assert "Sliding-mode observer" in report and "![" in report
    bands = report.split("## Credible bands")[1]  # both conformal bands are tabulated
    assert "| algebraic |" in bands and "| piisne_amortized |" in bands
    assert "| smo |" not in bands
    assert res["aggregate"]["algebraic"]["n"] == len(recs)
    again = compare(recs, tmp_path, methods=("algebraic",), jobs=0, progress=False)
    assert again["aggregate"]["algebraic"]["n"] == len(recs)  # resumed from the cached estimates


def test_ablation_variant_trains_without_the_li_loss(recs, params):
    from baroinv.comparisons.studies.benchmark import ABLATION, run_method

    est = run_method(ABLATION, recs[0], {"params": params, "files": {},
                                         "params_by_recording": {}})
    assert est.config["use_li_loss"] is False and est.method == ABLATION
    assert est.extra["train_seconds"] > 0
    n = len(recs[0]) // 2  # trained on the first half, and says so for the scoring
    assert est.extra["trained_on_s"] == [recs[0].t[0], recs[0].t[n - 1]]


def test_events_come_from_metadata_or_the_file_beside_the_recording(tmp_path):
    from types import SimpleNamespace

    from baroinv.baroreflex.data.events import events_of

    src = tmp_path / "r.csv"
    src.write_text("t,H\n0,70\n")
    assert events_of(SimpleNamespace(metadata={"source": str(src)})) == []
    (tmp_path / "r.events.csv").write_text("t,label\n30,tilt start\n")
    assert events_of(SimpleNamespace(metadata={"source": str(src)})) == [(30.0, "tilt start")]
    given = SimpleNamespace(metadata={"source": str(src), "events": [(5, "cold pressor")]})
    assert events_of(given) == [(5.0, "cold pressor")]
    (tmp_path / "r.events.csv").write_text("no header\n")
    assert events_of(SimpleNamespace(metadata={"source": str(src)})) == []  # figure only
    assert events_of(SimpleNamespace(metadata={})) == []


def test_compare_trajectory_figure_marks_the_events(recs, tmp_path, monkeypatch):
    from dataclasses import replace

    from baroinv.comparisons.studies import compare_figures

    seen = []
    original = compare_figures.plot_reconstruction

    def spy(recording, ests, path, title=None, fmt=None, events=None):
        seen.append(events)
        return original(recording, ests, path, title, fmt, events)

    monkeypatch.setattr(compare_figures, "plot_reconstruction", spy)
    rec = replace(recs[0], metadata={**recs[0].metadata, "events": [(60.0, "Valsalva")]})
    compare([rec], tmp_path, methods=("algebraic",), jobs=0, progress=False)
    assert seen == [[(60.0, "Valsalva")]]
    assert (tmp_path / f"trajectories_{rec.name}.png").exists()


def test_bench_regularizer_seed_ranges_and_paired_ratios():
    from baroinv.comparisons.bench.regularizer import parse_seeds, pooled_table, summary_lines

    assert parse_seeds("1400-1402,1500") == [1400, 1401, 1402, 1500]
    rows = []
    for seed, (tv2, tv) in {1: (0.004, 0.002), 2: (0.002, 0.003)}.items():
        for column, value in (("static", 0.008), ("algebraic", 0.005), ("ocp, tv2", tv2),
                              ("ocp, tv2+tv", tv)):
            rows.append({"scenario": "slow", "seed": seed, "recording": f"slow_{seed}",
                         "params": "nominal", "column": column, "ok": True,
                         "Psp_smape": value, "Psp_nrmse": 5 * value})
    lines = summary_lines(rows)
    assert "paired tv2+tv / tv2, slow: mean 1.000, median 1.000, worse by > 10 % on 1 of 2" \
        in lines
    assert "above 0.012 on 1 of 2" in lines[0]
    assert pooled_table(rows)[2] == ("| slow | 0.0080 / 0.0400 | 0.0050 / 0.0250 | "
                                     "0.0030 / 0.0150 | 0.0025 / 0.0125 | 2 |")
