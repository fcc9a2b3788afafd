"""Property-based checks (hypothesis): bad input is the project's one error, never a crash.

Three targets, >= 200 generated cases each: the recording CSV reader, the readers' entry
point ``baroinv.baroreflex.data.readers.read_sources`` and the config loader (TOML -> typed
configs).
Every case must either succeed or raise the target's one error type with a one-line
message; any other exception (or a RuntimeWarning, an error under pytest's settings) fails.
The readers' target found readers leaking ValueError, IndexError and scipy's MatReadError on
empty or malformed files; read_sources now says "not a readable <format> file" instead.
"""

import math
import string
import tempfile
from pathlib import Path

import pytest
from baroinv.baroreflex.config import ConfigError, from_mapping
from baroinv.baroreflex.data.readers import read_sources
from baroinv.baroreflex.data.recording import RecordingError, read_recording_csv
from baroinv.baroreflex.estimators import registry as methods
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from baroinv.cli import config_sections, load_config, method_config, params_from

CASES = settings(max_examples=200, deadline=None, derandomize=True,
                 suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large])

WORK = Path(tempfile.mkdtemp(prefix="baroinv-properties-"))

# ------------------------------------------------------------------ CSV text

number = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.integers(-10**6, 10**6).map(str),
    st.floats(0, 2000).map(lambda x: f"{x:.3f}"),
    st.sampled_from(["", " ", "nan", "inf", "-inf", "1e300", "-1e308", "1e-320", "abc",
                     "\"80\"", "1,5", "0x10", "١٢", "80 bpm", "\x00", "\"", "\"\"\"",
                     "8" * 300]),
)
column = st.sampled_from(["t", "H", "P", "Psp", " t ", "h", "x", "", "\ufeffH", "t\"", "H"])


@st.composite
def csv_text(draw):
    header = draw(st.lists(column, min_size=0, max_size=5))
    n = draw(st.integers(0, 40))
    increasing = draw(st.booleans())
    rows = []
    for i in range(n):
        width = len(header) + draw(st.sampled_from([0, 0, 0, 0, -1, 1]))
        if increasing and header:
            cells = [f"{0.2 * i + draw(st.floats(0, 0.1)):.4f}"]
            cells += [f"{draw(st.floats(40, 140)):.2f}" for _ in range(max(0, width - 1))]
        else:
            cells = [draw(number) for _ in range(max(0, width))]
        rows.append(",".join(cells))
        if draw(st.integers(0, 9)) == 0:
            rows.append(draw(st.sampled_from(["", " ", ",", ",,,"])))
    newline = draw(st.sampled_from(["\n", "\r\n", "\r"]))
    bom = draw(st.sampled_from(["", "\ufeff"]))
    return bom + newline.join([",".join(header), *rows])


def _write(path: Path, content: str | bytes) -> Path:
    if isinstance(content, bytes):
        path.write_bytes(content)
    else:
        path.write_text(content, encoding="utf-8", errors="surrogatepass")
    return path


def _one_line(err, path):
    text = str(err)
    assert "\n" not in text and str(path) in text, text


@CASES
@given(st.one_of(csv_text(), st.text(max_size=400), st.binary(max_size=400)))
def test_csv_reader_succeeds_or_raises_recording_error(content):
    path = _write(WORK / "recording.csv", content)
    try:
        rec = read_recording_csv(path)
    except RecordingError as err:
        _one_line(err, path)
        return
    assert len(rec) >= 10 and all(math.isfinite(x) for x in rec.t)


# ------------------------------------------------------------------ readers' entry point


BEAT_CSV = ["beat_time", "rr_s", "rr_ms"]
OTHER_FORMATS = ["empatica", "t,H", "other", "mat", "hea", "txt"]


@st.composite
def reader_file(draw, kinds):
    kind = draw(st.sampled_from(kinds))
    values = draw(st.lists(st.one_of(st.floats(-5, 5000), number), min_size=0, max_size=30))
    if kind in ("beat_time", "rr_s", "rr_ms", "other"):
        head = kind if kind != "other" else draw(st.sampled_from(["x", "beat", ""]))
        text = "\n".join([head, *map(str, values)])
        return "csv", text.encode("utf-8", "surrogatepass")
    if kind == "empatica":
        text = "\n".join(map(str, values))
        return "csv", text.encode("utf-8", "surrogatepass")
    if kind == "t,H":
        return "csv", ("t,H\n" + "\n".join(f"{i},{v}" for i, v in enumerate(values))).encode(
            "utf-8", "surrogatepass")
    if kind == "mat":
        return "mat", draw(st.one_of(st.binary(max_size=300),
                                     st.binary(max_size=200).map(lambda b: b"MATLAB 5.0 "
                                                                 + b" " * 113 + b)))
    if kind == "hea":
        text = draw(st.sampled_from(["", "rec 1 250 1000\n", "rec 1 250 x\n", "\x00\x01"]))
        return "hea", text.encode()
    return "txt", draw(st.binary(max_size=100))


@CASES
@given(reader_file(BEAT_CSV + OTHER_FORMATS))
def test_readers_entry_point_succeeds_or_raises_recording_error(case):
    suffix, content = case
    folder = WORK / "readers"
    folder.mkdir(exist_ok=True)
    path = folder / f"source.{suffix}"
    path.write_bytes(content)
    try:
        sources = read_sources(path)
    except RecordingError as err:
        assert "\n" not in str(err), str(err)
        return
    assert isinstance(sources, list)


# ------------------------------------------------------------------ config loader

SECTION_NAMES = st.one_of(st.sampled_from(config_sections() + ("algebriac", "margins", "OCP")),
                          st.text(string.ascii_lowercase + "_", min_size=1, max_size=8))
KEY_NAMES = st.sampled_from(
    ["H0_bpm", "DeltaV", "R_a", "preprocess", "margins", "metrics", "eps_sat", "eps_deg",
     "savgol_window_s", "savgol_order", "fs_hz", "despike", "max_iter", "tol", "lam",
     "scheme", "window_samples", "batch_size", "adam_lr", "n_eps_sat", "bounds", "T", "U",
     "eps_sat_range", "seed", "weights", "bogus", "trim_start_s"])
toml_value = st.one_of(
    st.integers(-3, 10**4), st.floats(allow_nan=True, allow_infinity=True), st.booleans(),
    st.text(string.ascii_letters + "0123456789 .", max_size=6),
    st.lists(st.floats(-1, 20), max_size=3), st.sampled_from([0, 1, 2, 0.5, 1.9, 12.0, 1e9]))


def _toml_scalar(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf") if math.isinf(v) \
            else repr(v)
    if isinstance(v, str):
        return '"' + v + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml_scalar(x) for x in v) + "]"
    return str(v)


@st.composite
def toml_text(draw):
    lines = []
    for key, value in draw(st.dictionaries(KEY_NAMES, toml_value, max_size=2)).items():
        lines.append(f"{key} = {_toml_scalar(value)}")  # top-level keys (not allowed)
    for section in draw(st.lists(SECTION_NAMES, unique=True, max_size=3)):
        sub = draw(st.sampled_from(["", ".margins", ".preprocess", ".bounds", ".bogus"]))
        lines.append(f"[{section}{sub}]")
        for key, value in draw(st.dictionaries(KEY_NAMES, toml_value, max_size=4)).items():
            if key not in ("preprocess", "margins", "metrics", "bounds"):
                lines.append(f"{key} = {_toml_scalar(value)}")
    return "\n".join(lines) + "\n"


@CASES
@given(st.one_of(toml_text(), toml_text(), st.text(max_size=200), st.binary(max_size=200)))
def test_config_loader_succeeds_or_raises_config_error(content):
    from baroinv.baroreflex.model.stability import Bounds
    from baroinv.comparisons.studies.stability_study import StudyConfig
    from baroinv.neural.train import PIISNEConfig

    path = _write(WORK / "config.toml", content)
    try:
        config = load_config(str(path))
        params = params_from(config)
        for method in methods.names():
            method_config(method, config, params)
        from_mapping(PIISNEConfig, config.get("piisne_train", {}), "[piisne_train] ")
        table = dict(config.get("stability", {}))
        from_mapping(Bounds, table.pop("bounds", {}), "[stability.bounds] ")
        from_mapping(StudyConfig, table, "[stability] ")
    except ConfigError as err:
        assert "\n" not in str(err), str(err)


@pytest.fixture(autouse=True, scope="module")
def _cleanup():
    yield
    import shutil

    shutil.rmtree(WORK, ignore_errors=True)
