"""baroinv: reconstruct arterial pressure and the baroreflex set-point from heart rate.

The Python API, for notebooks; the ``baroinv`` command line calls the same functions::

    import baroinv

    rec = baroinv.simulate(1, seed=3, duration_s=300, noise_bpm=1.0)[0]
    est = baroinv.estimate(rec, method="ocp")
    print(est.status, est.message)
    df = est.to_frame()                  # pandas, indexed by t [s]
    fig = baroinv.plot(est, recording=rec)   # inline in a notebook
    baroinv.save(est, "results")             # <name>.csv + <name>.json

Units: t in s, heart rate in bpm, pressures in mmHg. Heavy libraries (CasADi, PyTorch, Dask,
matplotlib) load only when a function needs them.
"""

from __future__ import annotations

from pathlib import Path as _Path

# One installed name (pyproject.toml maps baroreflex/, inverse_ocp/, neural/ and comparisons/
# to baroinv.baroreflex, baroinv.inverse_ocp, ...). An installed wheel holds them inside this
# package; in a source checkout they sit beside it, so the checkout's root joins the search
# path of this package and a checkout always runs as itself.
_CHECKOUT = _Path(__file__).resolve().parent.parent
if (_CHECKOUT / "pyproject.toml").is_file() and (_CHECKOUT / "baroreflex").is_dir():
    __path__.append(str(_CHECKOUT))

from baroinv.baroreflex.data.recording import Recording, RecordingError
from baroinv.baroreflex.estimators.registry import Method
from baroinv.baroreflex.estimators.registry import register as register_method
from baroinv.baroreflex.estimators.registry import unregister as unregister_method
from baroinv.baroreflex.estimators.result import Estimate, Flag, Status
from baroinv.baroreflex.model.left_inverse import Margins
from baroinv.baroreflex.model.parameters import Parameters
from baroinv.baroreflex.run.calibration import Calibration
from baroinv.baroreflex.run.estimate_files import read_estimate as load_estimate

__version__ = "0.2.0"

__all__ = [
    "Calibration", "Estimate", "Flag", "Margins", "Method", "Parameters", "Recording",
    "RecordingError", "Status", "PIISNE", "__version__", "calibrate", "check", "compare",
    "estimate", "ingest", "load_estimate", "methods", "plot", "read_recording", "register_method",
    "save",
    "simulate", "stability", "train", "unregister_method", "validate_bp",
]


def methods() -> list[str]:
    """Names of the registered estimators (``method=`` of :func:`estimate`)."""
    from baroinv.baroreflex.estimators import registry

    return registry.names()


def save(est: Estimate, outdir, name: str | None = None):
    """Write ``est`` as ``<outdir>/<name>.csv`` and ``<name>.json``, as the CLI does (``name``
    defaults to the recording's). Returns the two paths."""
    from baroinv.baroreflex.run.estimate_files import save_estimate

    return save_estimate(est, outdir, name)


def plot(est, *, recording: Recording | None = None, ax=None, events=None):
    """Figure of H, P, P_sp and s for one estimate or a list of them (with ``recording``'s
    measured H and truth where it has them); ``ax``: four axes to draw into. Returns the
    figure and never changes the matplotlib backend, so it shows inline in a notebook."""
    from baroinv.baroreflex.run.plotting import plot_estimates

    ests = list(est) if isinstance(est, list | tuple) else [est]
    return plot_estimates(ests, recording, axes=ax, interactive=ax is None, events=events)


def read_recording(source, *, name: str | None = None) -> Recording:
    """A validated :class:`Recording` from a recording CSV path, a pandas DataFrame (columns
    or index ``t`` [s], ``H`` [bpm], optional ``P``, ``Psp`` [mmHg]) or a ``(t, H)`` pair.

    Bad data raise :class:`RecordingError` naming the source, row and problem.
    """
    import os

    from baroinv.baroreflex.data.recording import read_recording_csv

    if isinstance(source, str | os.PathLike):
        return read_recording_csv(source, name=name)
    if isinstance(source, tuple | list) and len(source) == 2:
        t, H = source
        return Recording(t, H, name=name or "recording")
    if hasattr(source, "columns"):  # a DataFrame
        frame = source.reset_index() if "t" not in source.columns else source
        missing = [c for c in ("t", "H") if c not in frame.columns]
        if missing:
            raise RecordingError(name or "DataFrame", f"missing column(s) {', '.join(missing)}")
        cols = {c: frame[c].to_numpy(dtype=float) for c in ("t", "H", "P", "Psp")
                if c in frame.columns}
        return Recording(**cols, name=name or "recording")
    raise TypeError("read_recording takes a path, a DataFrame or a (t, H) pair")


def simulate(n: int = 1, *, seed: int = 0, params: Parameters | None = None,
             progress: bool = False, **options) -> list[Recording]:
    """``n`` synthetic recordings with ground truth P and Psp (paper VIII.C generator).

    ``options`` are fields of :class:`baroinv.baroreflex.data.synthetic.SyntheticConfig`, e.g.
    ``duration_s=600, fs_hz=5, noise_bpm=1.0, beats=True``.
    """
    from baroinv.baroreflex.data.synthetic import SyntheticConfig, generate

    cfg = SyntheticConfig(**options)
    bar = None
    if progress:
        from tqdm.auto import tqdm

        bar = tqdm(total=n, desc="simulate", unit="rec")
    try:
        return list(generate(n, seed, cfg, params, progress=bar.update if bar else None))
    finally:
        if bar is not None:
            bar.close()


def calibrate(recording: Recording, mode: str = "rest", *, params: Parameters | None = None,
              window_s: float = 60.0, reference=None) -> tuple[Parameters, dict]:
    """Per-recording H0 / DeltaV: ``mode`` "rest" (no reference) or "bp" (``reference`` =
    (t [s], P [mmHg]) cuff readings, else the recording's P over the first ``window_s``).
    Returns the calibrated parameters and a report."""
    from baroinv.baroreflex.run.calibration import calibrate as _calibrate

    return _calibrate(recording, params or Parameters(), Calibration(mode, window_s),
                      reference=reference)


def estimate(recording, method="ocp", *, params: Parameters | None = None,
             calibrate: str | Calibration | None = None, reference=None, config=None,
             **config_overrides) -> Estimate:
    """Reconstruct P and P_sp of ``recording`` (a Recording, or anything
    :func:`read_recording` takes).

    Args:
        method: a name from :func:`methods`, or a fitted estimator (e.g. a trained
            :class:`PIISNE`).
        params: model parameters (nominal when None).
        calibrate: "rest" or "bp" (see :func:`calibrate`), applied before estimating.
        config: the method's config object; ``config_overrides`` set its fields by name,
            e.g. ``estimate(rec, "ocp", lam=0.1, P_min=None)``.
    Returns an :class:`Estimate`; failure is data: ``est.status`` is ``Status.FAILED`` and
    ``est.message`` says why.
    """
    from baroinv.baroreflex.config import override
    from baroinv.baroreflex.run.pipeline import build_config, estimate_recording

    if not isinstance(recording, Recording):
        recording = read_recording(recording)
    if isinstance(method, str):
        cfg = override(config, **config_overrides) if config is not None else \
            build_config(method, **config_overrides)
    else:
        if config_overrides:
            raise ValueError("config overrides apply to registered methods, not to a fitted "
                             "estimator")
        cfg = config
    return estimate_recording(recording, method, params=params, config=cfg,
                              calibration=calibrate, reference=reference)


def check(recording, *, params: Parameters | None = None, margins: Margins | None = None):
    """The left-invertibility report (C_LI, A_stab) of a recording's filtered heart rate."""
    from baroinv.baroreflex.estimators.algebraic import AlgebraicConfig
    from baroinv.baroreflex.estimators.preprocess import filter_heart_rate
    from baroinv.baroreflex.model.left_inverse import admissibility_report

    if not isinstance(recording, Recording):
        recording = read_recording(recording)
    cfg = AlgebraicConfig()
    f = filter_heart_rate(recording, cfg.preprocess)
    return admissibility_report(f.t, f.H, f.dH, params or Parameters(), margins or cfg.margins)


def ingest(source, *, fs: float = 5.0) -> list[tuple[Recording, dict]]:
    """Real recordings (LabChart, CRSIDLab, WFDB, Empatica, beat CSVs: a file or a folder) ->
    (Recording on a uniform ``fs`` [Hz] grid, extraction report) pairs."""
    from baroinv.baroreflex.data.readers import read_sources
    from baroinv.baroreflex.run.ingest import ingest as _ingest

    return [_ingest(raw, fs) for raw in read_sources(source)]


def train(recordings, *, params: Parameters | None = None, progress: bool = True,
          **config_overrides):
    """A PIISNE trained on ``recordings`` (``config_overrides``: fields of
    ``baroinv.neural.train.PIISNEConfig``); pass it as ``method=`` to :func:`estimate`."""
    from baroinv.baroreflex.config import override
    from baroinv.neural.estimator import PIISNE
    from baroinv.neural.train import PIISNEConfig

    cfg = override(PIISNEConfig(), **config_overrides)
    return PIISNE(cfg, params).fit(list(recordings), progress=progress)


def compare(recordings, out, *, methods=None, params: Parameters | None = None, **options):
    """Every method on the same recordings, with a report in ``out`` (``baroinv compare``).
    Returns the aggregated result."""
    from baroinv.comparisons.studies import benchmark

    kwargs = {"methods": methods} if methods is not None else {}
    return benchmark.compare(list(recordings), out, params=params, **kwargs, **options)


def validate_bp(recordings, out, *, method: str = "ocp", **options):
    """P against measured MAP after calibration (``baroinv validate-bp``)."""
    from baroinv.comparisons.studies.validate_bp import validate

    return validate(list(recordings), out, method=method, **options)


def stability(out, *, params: Parameters | None = None, **options):
    """The stability-constant study (``baroinv stability``): sweep, sensitivity, checks."""
    from baroinv.comparisons.studies.stability_study import StudyConfig, run

    return run(out, StudyConfig(**options), params or Parameters())


def __getattr__(name):
    if name == "PIISNE":  # imports PyTorch, so only on first use
        from baroinv.neural.estimator import PIISNE

        return PIISNE
    raise AttributeError(f"module 'baroinv' has no attribute {name!r}")
