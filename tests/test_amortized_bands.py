"""Credible bands of the amortized PIISNE (split-conformal, noise-scaled)."""

import numpy as np
import pytest
from baroinv.baroreflex.data.synthetic import scenario
from baroinv.neural.amortized_bands import ConformalBand, score_quantiles
from baroinv.neural.solve import PIISNESolveConfig, estimate_amortized


@pytest.fixture(scope="module")
def recordings():
    return list(scenario("slow", duration_s=600).recordings(2, seed=920))


def test_band_orders_and_covers_on_a_seeded_set(recordings):
    cover = []
    for rec in recordings:
        est = estimate_amortized(rec)
        b = est.bands
        assert np.all(b["Psp_lo"] <= est.Psp) and np.all(est.Psp <= b["Psp_hi"])
        assert np.all(b["P_lo"] <= est.P) and np.all(est.P <= b["P_hi"])
        assert est.extra["band"]["level"] == 0.9
        cover.append(est.extra["band"]["Psp_coverage"])
    assert 0.8 <= np.mean(cover) <= 0.98, cover


def test_band_off_and_levels(recordings):
    est = estimate_amortized(recordings[0], config=PIISNESolveConfig(band=ConformalBand(0.0)))
    assert est.bands == {} and "band" not in est.extra
    q80, q95 = score_quantiles(0.8)[1], score_quantiles(0.95)[1]
    assert 0 < q80 < score_quantiles(0.9)[1] < q95
    with pytest.raises(ValueError, match="calibrated for levels"):
        ConformalBand(0.999)
