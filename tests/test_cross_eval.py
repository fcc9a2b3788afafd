"""Cross-subject evaluation: per-recording models beside the reference methods."""

import numpy as np
import pytest
from baroinv.baroreflex.data.synthetic import SyntheticConfig, generate
from baroinv.baroreflex.model.parameters import Parameters
from baroinv.comparisons.studies.cross_eval import cross_eval
from baroinv.neural.train import PIISNEConfig


@pytest.mark.slow
def test_cross_eval_puts_reference_methods_beside_the_models(tmp_path):
    recs = list(generate(2, seed=61, config=SyntheticConfig(duration_s=120, fs_hz=5,
                                                            noise_bpm=1.0)))
    cfg = PIISNEConfig(train_samples=400, lbfgs_iterations=20, batch_size=200)
    res = cross_eval(recs, cfg, Parameters(), tmp_path, jobs=0, progress=False)  # in process
    assert res["columns"][len(res["sources"]):] == ["piisne_amortized", "static"]
    M = res["matrices"][("smape", "Psp")]
    assert M.shape == (2, len(res["columns"]))
    assert np.all(np.isfinite(M[:, len(res["sources"]):]))  # every target, both references
    header = (tmp_path / "cross_smape_Psp.csv").read_text().splitlines()[0]
    assert header.endswith("piisne_amortized,static")
    assert {r["source"] for r in res["rows"]} >= {"piisne_amortized", "static"}
