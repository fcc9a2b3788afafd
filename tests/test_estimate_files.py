"""Estimate files: columns, optional band columns, round trip."""

import numpy as np
from baroinv.baroreflex.estimators.result import BAND_COLUMNS, COLUMNS, Estimate, Status
from baroinv.baroreflex.run.estimate_files import read_estimate, save_estimate


def make(n=20, bands=True):
    t = np.arange(n) * 0.2
    x = np.linspace(80, 90, n)
    est = Estimate(t=t, H=x, P=x, Psp=x + 1, s=np.full(n, .5), Y=np.zeros(n), D=np.ones(n) * 2,
                   flags=np.zeros(n, int), method="m", status="success", message="ok")
    if bands:
        est.bands = {"P_lo": x - 1, "P_hi": x + 1, "Psp_lo": x, "Psp_hi": x + 2}
    return est


def test_bands_round_trip_and_header(tmp_path):
    est = make()
    csv_path, _ = save_estimate(est, tmp_path, "a")
    assert csv_path.read_text().splitlines()[0] == ",".join((*COLUMNS, *BAND_COLUMNS))
    back = read_estimate(tmp_path, "a")
    assert back.status is Status.SUCCESS
    for c in BAND_COLUMNS:
        np.testing.assert_allclose(back.bands[c], est.bands[c], rtol=1e-9)
    assert list(back.to_frame().columns) == [*COLUMNS[1:], *BAND_COLUMNS]


def test_without_bands_the_columns_are_the_contract(tmp_path):
    csv_path, _ = save_estimate(make(bands=False), tmp_path, "b")
    assert csv_path.read_text().splitlines()[0] == ",".join(COLUMNS)
    assert read_estimate(tmp_path, "b").bands == {}
