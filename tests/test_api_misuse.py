"""Python-API misuse raises a typed error naming the argument, never a deep AttributeError
(the misuses a newcomer's notebook met: params as a dict or a string, calibrate=1, a string
where a Method record belongs, complex or text samples)."""

import warnings

import numpy as np
import pytest

import baroinv


@pytest.fixture(scope="module")
def rec():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return baroinv.simulate(1, seed=1, duration_s=60)[0]


@pytest.mark.parametrize("params, hint", [({"H0_bpm": 80.0}, "Parameters\\(\\*\\*d\\)"),
                                          ("nominal", "not str")])
def test_params_that_are_not_parameters_are_refused_by_name(rec, params, hint):
    with pytest.raises(TypeError, match=f"params: expected a baroinv.Parameters.*{hint}"):
        baroinv.estimate(rec, "static", params=params)
    with pytest.raises(TypeError, match="params: "):
        baroinv.simulate(1, params=params)
    with pytest.raises(TypeError, match="params: "):
        baroinv.calibrate(rec, "rest", params=params)
    with pytest.raises(TypeError, match="params: "):
        baroinv.check(rec, params=params)


def test_calibrate_must_be_a_mode_or_a_calibration(rec):
    with pytest.raises(TypeError, match="calibrate: expected 'rest', 'bp'.* not int"):
        baroinv.estimate(rec, "static", calibrate=1)


def test_register_method_takes_a_method_record():
    with pytest.raises(TypeError, match="method: expected a baroinv.Method record, not str"):
        baroinv.register_method("x")


@pytest.mark.parametrize("H, kind", [(np.arange(50.0) + 70 + 1j, "complex128"),
                                     (["70"] * 50, "<U2")])
def test_a_recording_of_complex_or_text_samples_is_refused(H, kind):
    with pytest.raises(baroinv.RecordingError, match=f"column H holds {kind} values"):
        baroinv.Recording(np.arange(50.0), H)
    assert len(baroinv.Recording(np.arange(50), np.full(50, 70))) == 50  # integers are numbers


@pytest.mark.parametrize("argv, message", [
    (["simulate", "--n", "-1"], "argument --n: -1 is not a count"),
    (["simulate", "--duration", "1e12"], "argument --duration: 1e12 is outside (0, 86400] s"),
    (["simulate", "--duration", "nan"], "argument --duration: nan is outside"),
    (["ingest", "x.csv", "--fs", "1e6"], "argument --fs: 1e6 is outside (0, 100] Hz")])
def test_sizes_that_would_exhaust_memory_are_refused_in_one_line(argv, message, tmp_path,
                                                                 capsys):
    from baroinv.cli import main

    with pytest.raises(SystemExit) as exit_:
        main([*argv, "--out", str(tmp_path / "out")])
    assert exit_.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert message in err[-1] and not (tmp_path / "out").exists()
