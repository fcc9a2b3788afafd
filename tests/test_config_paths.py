"""One strict config on every path: the same invalid value gives the same one-line message
from a TOML table (load_toml + from_mapping), from ``--config FILE`` on the command line and
from ``baroinv.estimate(rec, method, **overrides)`` (baroinv.baroreflex.config.override)."""

import json
from dataclasses import asdict, dataclass, field
from typing import Annotated, Literal

import numpy as np
import pytest
from baroinv.baroreflex.config import ConfigError, from_mapping, load_toml, override
from baroinv.baroreflex.estimators import registry as methods
from baroinv.baroreflex.model.left_inverse import Margins
from baroinv.inverse_ocp.problem import OCPConfig, SolverOptions
from pydantic import Field

import baroinv
from baroinv.cli import main

#: (method, TOML text of its section, the same values as overrides, what the message says
#: after the location prefix)
CASES = [
    ("ocp", "[ocp.solver]\nmax_iter = 200.5\n", {"max_iter": 200.5},
     "solver.max_iter: expected an integer, got a number (200.5)"),
    ("ocp", "[ocp.solver]\nmax_iter = \"200\"\n", {"max_iter": "200"},
     "solver.max_iter: expected an integer, got a string ('200')"),
    ("ocp", "[ocp.solver]\nverbose = \"no\"\n", {"verbose": "no"},
     "solver.verbose: expected true or false, got a string ('no')"),
    ("algebraic", "[algebraic.preprocess]\ndespike = 1\n", {"despike": 1},
     "preprocess.despike: expected true or false, got an integer (1)"),
    ("ocp", "[ocp.weighting]\nlam = true\n", {"lam": True},
     "weighting.lam: expected a number, got a boolean (true)"),
    ("ocp", "[ocp.weighting]\nlam = inf\n", {"lam": float("inf")},
     "weighting.lam: inf is not a finite number"),
    ("wiener", "[wiener]\nsmoothing_hz = nan\n", {"smoothing_hz": float("nan")},
     "smoothing_hz: nan is not a finite number"),
    ("algebraic", "[algebraic.preprocess]\nsavgol_window_s = -4.0\n", {"savgol_window_s": -4.0},
     "preprocess.savgol_window_s: -4.0 is negative"),
    ("ocp", "[ocp.problem.margins]\neps_sat = 0.7\n", {"eps_sat": 0.7},
     "problem.margins: need 0 <= eps_sat < 0.5"),
    ("ocp", "[ocp.transcription]\nscheme = \"euler\"\n", {"scheme": "euler"},
     "transcription.scheme: expected one of 'trapezoidal' or 'radau', got a string ('euler')"),
    ("ocp", "[ocp.weighting]\nlamda = 0.1\n", {"weighting.lamda": 0.1},
     "weighting: no setting named 'lamda' (known: "),
    ("ocp", "[ocp]\nlamda = 0.1\n", {"lamda": 0.1}, "did you mean weighting.lam?"),
    ("ocp", "[ocp.weighting]\ntv_on_s = [1.0, 2.0, 3.0]\n", {"tv_on_s": [1.0, 2.0, 3.0]},
     "weighting.tv_on_s: expected 2 values, got 3"),
    ("ocp", "[ocp.weighting.window]\ngrid_s = [1.0, \"a\"]\n", {"grid_s": [1.0, "a"]},
     "weighting.window.grid_s[1]: expected a number, got a string ('a')"),
    ("ocp", "[ocp]\nsolver = 3\n", {"solver": 3},
     "solver: expected a table of SolverOptions settings (or a SolverOptions), got an integer"),
    ("ocp", "[ocp.solver]\nmax_iter = 50\ntol = -1.0\n", {"solver": {"max_iter": 50, "tol": -1.0}},
     "solver.tol: -1.0 is negative"),
    ("ukf", "[ukf]\ncv_every = 2.5\n", {"cv_every": 2.5},
     "cv_every: expected an integer, got a number (2.5)"),
]


def _without_location(message: str, method: str) -> str:
    """The message after its location prefix: ``[section] `` (TOML, the CLI) or the config
    class's name (an override without one)."""
    m = methods.get(method)
    for label in (f"[{m.section}] ", f"[{m.section}]", f"{m.config_class.__name__}.",
                  m.config_class.__name__):
        if message.startswith(label):
            return message[len(label):]
    raise AssertionError(f"no location prefix: {message}")


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    t = np.arange(0.0, 120.0, 0.2)
    H = 75.0 + 3.0 * np.sin(2 * np.pi * t / 40.0)
    path = tmp_path_factory.mktemp("rec") / "r.csv"
    path.write_text("t,H\n" + "".join(f"{a:g},{b:.4f}\n" for a, b in zip(t, H, strict=True)))
    return path, baroinv.read_recording((t, H))


@pytest.mark.parametrize("method, toml, overrides, expected", CASES)
def test_same_value_same_message_on_every_path(tmp_path, capsys, recording, method, toml,
                                               overrides, expected):
    csv, rec = recording
    m = methods.get(method)
    cfg_file = tmp_path / "c.toml"
    cfg_file.write_text(toml)

    with pytest.raises(ConfigError) as from_toml:
        from_mapping(m.config_class, load_toml(cfg_file).get(m.section, {}), f"[{m.section}] ")
    message = str(from_toml.value)
    assert "\n" not in message and expected in message, message

    assert main(["solve", str(csv), "--method", method, "--out", str(tmp_path / "out"),
                 "--config", str(cfg_file)]) == 1
    assert capsys.readouterr().err.strip().splitlines() == [f"baroinv: error: {message}"]

    with pytest.raises(ConfigError) as from_override:
        override(m.default_config(), f"[{m.section}] ", **overrides)
    assert str(from_override.value) == message

    with pytest.raises(ConfigError) as from_estimate:
        baroinv.estimate(rec, method, **overrides)
    assert _without_location(str(from_estimate.value), method) == \
        _without_location(message, method)


def test_an_int_field_refuses_a_fraction_and_a_bool_field_a_word():
    with pytest.raises(ConfigError, match="max_iter: expected an integer"):
        override(OCPConfig(), max_iter=200.5)
    with pytest.raises(ConfigError, match="verbose: expected true or false"):
        override(OCPConfig(), verbose="no")
    assert override(OCPConfig(), max_iter=np.int64(50)).solver.max_iter == 50


def test_a_config_object_of_the_wrong_class_is_refused_with_one_message(recording):
    _, rec = recording
    expected = "problem.margins: expected a table of Margins settings (or a Margins), got a " \
               "SolverOptions object"
    with pytest.raises(ConfigError) as direct:
        override(OCPConfig(), "[ocp] ", margins=SolverOptions())
    assert str(direct.value) == f"[ocp] {expected}"
    with pytest.raises(ConfigError) as through_api:
        baroinv.estimate(rec, "ocp", margins=SolverOptions())
    assert _without_location(str(through_api.value), "ocp") == expected
    with pytest.raises(ConfigError, match="expected a config object"):
        override({"solver": {}}, max_iter=5)


def test_a_nested_override_by_dict_or_object_equals_the_toml_table(tmp_path):
    cfg_file = tmp_path / "c.toml"
    cfg_file.write_text("[ocp.solver]\nmax_iter = 50\n\n[ocp.problem.margins]\neps_sat = 0.02\n")
    from_toml = from_mapping(OCPConfig, load_toml(cfg_file)["ocp"], "[ocp] ")
    by_dict = override(OCPConfig(), solver={"max_iter": 50}, problem={"margins": {"eps_sat": 0.02}})
    by_object = override(OCPConfig(), solver={"max_iter": 50}, margins=Margins(eps_sat=0.02))
    assert from_toml == by_dict == by_object
    assert by_dict.solver.tol == OCPConfig().solver.tol  # the rest of the table is kept
    merged = override(OCPConfig(), solver={"max_iter": 50}, tol=1e-6)
    assert (merged.solver.max_iter, merged.solver.tol) == (50, 1e-6)


def test_a_partial_nested_table_keeps_the_parent_default():
    # static's window grid differs from WindowChoice's own default: a partial [static.window]
    # must change only what it names
    cfg = from_mapping(methods.get("static").config_class, {"window": {"factor": 2.0}})
    default = methods.get("static").default_config()
    assert cfg.window.factor == 2.0 and cfg.window.grid_s == default.window.grid_s


@pytest.mark.parametrize("method", methods.names())
def test_every_default_config_passes_its_own_schema(method):
    m = methods.get(method)
    cfg = m.default_config()
    assert from_mapping(m.config_class, asdict(cfg)) == cfg


@dataclass(frozen=True)
class _Choice:
    mode: Literal["fast", "exact"] = "fast"
    counts: tuple[int, ...] = field(default=(1, 2))
    offset: Annotated[float, Field(ge=-1.0, le=1.0)] = 0.0  # its own range, negatives in it


def test_a_literal_field_takes_only_its_choices(tmp_path):
    cfg_file = tmp_path / "c.toml"
    cfg_file.write_text("[choice]\nmode = \"fastest\"\n")
    with pytest.raises(ConfigError) as from_toml:
        from_mapping(_Choice, load_toml(cfg_file)["choice"], "[choice] ")
    with pytest.raises(ConfigError) as from_override:
        override(_Choice(), "[choice] ", mode="fastest")
    assert str(from_toml.value) == str(from_override.value) == \
        "[choice] mode: expected one of 'fast' or 'exact', got a string ('fastest')"
    assert override(_Choice(), mode="exact", counts=[3]).counts == (3,)


def test_a_misspelt_section_gets_a_did_you_mean(tmp_path, capsys, recording):
    csv, _ = recording
    cfg_file = tmp_path / "c.toml"
    cfg_file.write_text("[ocpp.solver]\nmax_iter = 50\n")
    assert main(["solve", str(csv), "--method", "ocp", "--out", str(tmp_path / "out"),
                 "--config", str(cfg_file)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown section [ocpp]" in err[0], err
    assert err[0].endswith("did you mean [ocp]?"), err


@dataclass(frozen=True)
class _Holder:
    margins: Margins = field(default_factory=Margins)


@dataclass(frozen=True)
class _Outer:
    inner: _Holder = field(default_factory=_Holder)
    margins: Margins | None = None


@dataclass(frozen=True)
class _Twins:
    a: _Holder = field(default_factory=_Holder)
    b: _Holder = field(default_factory=_Holder)


def test_a_name_means_the_shallowest_setting_and_a_tie_is_ambiguous():
    cfg = override(_Outer(), margins=Margins(eps_sat=0.02))
    assert cfg.margins == Margins(eps_sat=0.02) and cfg.inner == _Holder()
    assert override(_Outer(), eps_sat=0.03).margins == Margins(eps_sat=0.03)  # from None
    with pytest.raises(ConfigError, match=r"'eps_sat' is ambiguous \(a.margins.eps_sat, "):
        override(_Twins(), eps_sat=0.02)
    assert override(_Twins(), **{"b.margins.eps_sat": 0.02}).b.margins.eps_sat == 0.02


def test_a_field_with_its_own_range_is_checked_against_it():
    assert override(_Choice(), offset=-0.5).offset == -0.5
    with pytest.raises(ConfigError) as too_big:
        override(_Choice(), "[choice] ", offset=2.0)
    assert str(too_big.value) == "[choice] offset: 2.0 must be <= 1.0"
    with pytest.raises(ConfigError, match="counts\\[0\\]: -1 is negative"):
        from_mapping(_Choice, {"counts": [-1]})


@pytest.mark.parametrize("argv, expected", [
    (["--method", "algebraic", "--gains", "g.json"], "--gains is for --method smo"),
    (["--method", "smo", "--weights", "w.pt"], "--weights is for --method piisne or "
     "piisne_amortized"),
    (["--method", "algebraic", "--verbose"], "--verbose: method algebraic has no solver log"),
    (["--method", "static", "--band", "0.8"], "--band: method static computes no credible band"),
])
def test_solve_flags_are_checked_against_the_method(tmp_path, capsys, recording, argv, expected):
    csv, _ = recording
    (tmp_path / "g.json").write_text("{}")
    (tmp_path / "w.pt").write_text("")
    argv = [str(tmp_path / a) if a.endswith((".json", ".pt")) else a for a in argv]
    assert main(["solve", str(csv), *argv, "--out", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"baroinv: error: {expected}"], err


def test_a_flag_goes_through_the_same_schema_as_the_file(tmp_path, capsys, recording):
    csv, _ = recording
    cfg_file = tmp_path / "c.toml"
    cfg_file.write_text("[piisne_train]\nseed = -1\n")
    out = str(tmp_path / "m.pt")
    assert main(["train", str(csv), "--out", out, "--config", str(cfg_file)]) == 1
    from_file = capsys.readouterr().err.strip()
    assert main(["train", str(csv), "--out", out, "--seed", "-1"]) == 1
    assert capsys.readouterr().err.strip() == from_file == \
        "baroinv: error: [piisne_train] seed: -1 is negative (a time, rate, count, size or " \
        "weight must be >= 0)"


def test_band_and_file_flags_reach_the_config_the_workers_get(tmp_path, recording):
    csv, _ = recording
    out = tmp_path / "out"
    assert main(["solve", str(csv), "--method", "algebraic", "--band", "0.8", "--out", str(out),
                 "--no-progress"]) == 0
    written = json.loads((out / "r.json").read_text())
    assert written["config"]["band"]["level"] == 0.8


def test_a_config_object_of_another_method_is_refused_by_estimate():
    from baroinv.baroreflex.estimators.static import StaticConfig

    import baroinv

    rec = baroinv.simulate(1, seed=4, duration_s=60)[0]
    with pytest.raises(TypeError, match="config: method 'algebraic' needs its AlgebraicConfig, "
                                        "not a StaticConfig"):
        baroinv.estimate(rec, "algebraic", config=StaticConfig())


@pytest.mark.parametrize("text, message", [
    ("a = " + "[" * 5000 + "]" * 5000 + "\n", "nested too deeply"),
    ("x = " + "{a = " * 3000 + "1" + "}" * 3000 + "\n", "nested too deeply"),
    ("[params]\nH0_bpm = " + "9" * 5000 + "\n", "a value cannot be read"),
    ("[params]\nH0_bpm = \xff\n", None)])
def test_a_hostile_toml_file_is_one_config_error(tmp_path, text, message):
    from baroinv.baroreflex.config import ConfigError, load_toml

    path = tmp_path / "c.toml"
    path.write_bytes(text.encode("latin-1") if message is None else text.encode())
    with pytest.raises(ConfigError, match=message or "not a UTF-8 text file") as err:
        load_toml(path)
    assert "\n" not in str(err.value)
