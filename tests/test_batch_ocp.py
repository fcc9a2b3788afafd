"""Batch solving with the OCP: parallel processes, infeasible recordings, Dask."""

import json

import numpy as np
import pytest
from baroinv.baroreflex.data.recording import Recording, write_recording_csv
from baroinv.baroreflex.data.synthetic import SyntheticConfig, generate
from baroinv.baroreflex.run.batch import run_batch
from baroinv.baroreflex.run.pipeline import solve_file

from baroinv.cli import main


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    d = tmp_path_factory.mktemp("ocp_in")
    for rec in generate(2, seed=31, config=SyntheticConfig(duration_s=150, fs_hz=5,
                                                          noise_bpm=1.0)):
        write_recording_csv(rec, d / f"{rec.name}.csv")
    t = np.arange(0.0, 150.0, 0.2)
    H = 95.0 + np.random.default_rng(0).normal(0, 1, t.size)
    H[(t > 60) & (t < 75)] = 45.0
    write_recording_csv(Recording(t, H, name="dip45"), d / "dip45.csv")
    return d


def test_infeasible_recording_fails_alone(folder, tmp_path, capsys):
    out = tmp_path / "out"
    code = main(["solve", str(folder), "--method", "ocp", "--out", str(out), "--jobs", "2",
                 "--no-progress"])
    text = capsys.readouterr().out
    assert code == 1
    assert "2 done, 0 skipped (already done), 1 failed" in text
    assert "FAILED dip45:" in text and "H below the reachable band 58.7 bpm" in text
    assert not (out / "dip45.json").exists() and not (out / "dip45.csv").exists()
    diag = json.loads(next(out.glob("sim_*.json")).read_text())
    assert diag["method"] == "ocp" and diag["iterations"] > 0
    assert "active_constraints" in diag and diag["status"].startswith("success")


def test_dask_local_cluster_runs_the_same_batch(folder, tmp_path):
    distributed = pytest.importorskip("distributed")
    out = tmp_path / "dask"
    tasks = [(p.stem, (str(p), "ocp", str(out), {}, {}, False, False))
             for p in sorted(folder.glob("sim_*.csv"))]
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=None) as cluster:
        summary = run_batch(solve_file, tasks, scheduler=cluster.scheduler_address,
                            progress=False)
    assert [r.status for r in summary.results] == ["done", "done"]
    assert len(list(out.glob("*.json"))) == 2
