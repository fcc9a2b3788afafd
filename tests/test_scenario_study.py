import json

from baroinv.comparisons.studies.scenario_study import ORACLE_WINDOWS_S, oracle_configs

from baroinv.cli import main


def test_compare_on_a_scenario_folder_reports_defaults_oracles_and_true_params(tmp_path):
    sim = tmp_path / "sim"
    for name in ("slow", "mismatch"):
        assert main(["simulate", "--scenario", name, "--n", "1", "--seed", "3", "--duration",
                     "120", "--out", str(sim / name), "--no-progress"]) == 0
    out = tmp_path / "cmp"
    rc = main(["compare", str(sim / "slow"), str(sim / "mismatch"), "--out", str(out),
               "--methods", "static,algebraic", "--jobs", "0", "--no-progress"])
    assert rc == 0
    report = (out / "report.md").read_text()
    assert "## Per scenario" in report
    for row in ("| slow | algebraic |", "| slow | algebraic oracle |",
                "| mismatch | static@true |", "| mismatch | algebraic@true |"):
        assert row in report
    agg = json.loads((out / "metrics.json").read_text())["scenarios"]["aggregate"]
    a = agg["slow"]["algebraic"]["Psp_smape"][0]
    assert agg["slow"]["algebraic oracle"]["Psp_smape"][0] <= a  # the oracle is a minimum
    # nominal parameters on perturbed-parameter data are biased; the true ones are not
    mm = agg["mismatch"]
    assert mm["algebraic@true"]["Psp_smape"][0] < mm["algebraic"]["Psp_smape"][0]


def test_oracle_grids_fix_the_knob():
    cfgs = oracle_configs("algebraic")
    assert len(cfgs) == len(ORACLE_WINDOWS_S)
    assert all(not c.window.adaptive for _, c in cfgs)
    assert [c.preprocess.savgol_window_s for _, c in cfgs] == list(ORACLE_WINDOWS_S)
    assert all(c.weighting.lam is not None for _, c in oracle_configs("ocp"))
    assert all(c.q_Psp is not None for _, c in oracle_configs("ukf"))


def test_methods_without_a_grid_report_their_default_only():
    from baroinv.baroreflex.data.synthetic import scenario
    from baroinv.baroreflex.model.parameters import Parameters
    from baroinv.comparisons.studies.scenario_study import STUDY_METHODS, study_recording

    assert {"smo", "piisne_amortized"} <= set(STUDY_METHODS)
    assert oracle_configs("piisne_amortized") == [] and oracle_configs("smo") == []
    rec = next(iter(scenario("slow", duration_s=120).recordings(1, seed=4)))
    rows = study_recording(rec, "piisne_amortized", Parameters())
    assert [r["method"] for r in rows] == ["piisne_amortized"] and not rows[0]["failed"]
