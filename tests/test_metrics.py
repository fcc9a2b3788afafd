import numpy as np
import pytest
from baroinv.baroreflex.estimators.metrics import MetricsConfig, nrmse, score, smape


def test_smape_and_nrmse_by_hand():
    x = np.array([100.0, 110.0, 120.0])
    y = np.array([100.0, 100.0, 130.0])
    assert smape(x, y) == pytest.approx((0 + 20 / 210 + 20 / 250) / 3)
    assert nrmse(x, y) == pytest.approx(np.sqrt(200 / 3) / 20)
    assert smape(x, x) == 0 and nrmse(x, x) == 0


def test_score_trims_and_reports_constant_predictor():
    t = np.arange(0.0, 100.0, 1.0)
    truth = np.where(t < 50, 80.0, 100.0)
    est = truth.copy()
    est[:20] = 0.0  # inside the 20 s trim: must not count
    s = score(t, truth, est, MetricsConfig(trim_start_s=20.0, trim_end_s=5.0))
    assert s["smape"] == 0 and s["n_scored"] == 75
    assert s["constant_nrmse"] == pytest.approx(np.std(truth[20:95]) / 20)
