"""baroinv: reconstruct arterial pressure and the baroreflex set-point from heart rate.

The Python API, for notebooks; the ``baroinv`` command line calls the same functions::

    import baroinv

    rec = baroinv.simulate(1, seed=3, duration_s=300, noise_bpm=1.0)[0]
    est = baroinv.estimate(rec, method="ocp")
    print(est.status, est.message)
    df = est.to_frame()                  # pandas, indexed by t [s]
    fig = est.plot(recording=rec)        # inline in a notebook
    est.save("results")                  # <name>.csv + <name>.json

Units: t in s, heart rate in bpm, pressures in mmHg. Heavy libraries (CasADi, PyTorch, Dask,
matplotlib) load only when a function needs them.
"""

from __future__ import annotations

from baroreflex.calibration import Calibration
from baroreflex.estimate import Estimate, Flag, Status
from baroreflex.estimate import read_estimate as load_estimate
from baroreflex.left_inverse import Margins
from baroreflex.methods import Method
from baroreflex.methods import register as register_method
from baroreflex.methods import unregister as unregister_method
from baroreflex.parameters import Parameters
from baroreflex.recording import Recording, RecordingError

__version__ = "0.2.0"

__all__ = [
    "Calibration", "Estimate", "Flag", "Margins", "Method", "Parameters", "Recording",
    "RecordingError", "Status", "PIISNE", "__version__", "calibrate", "check", "compare",
    "estimate", "ingest", "load_estimate", "methods", "read_recording", "register_method",
    "simulate", "stability", "train", "unregister_method", "validate_bp",
]


def methods() -> list[str]:
    """Names of the registered estimators (``method=`` of :func:`estimate`)."""
    from baroreflex import methods as registry

    return registry.names()


def read_recording(source, *, name: str | None = None) -> Recording:
    """A validated :class:`Recording` from a recording CSV path, a pandas DataFrame (columns
    or index ``t`` [s], ``H`` [bpm], optional ``P``, ``Psp`` [mmHg]) or a ``(t, H)`` pair.

    Bad data raise :class:`RecordingError` naming the source, row and problem.
    """
    import os

    from baroreflex.recording import read_recording_csv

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

    ``options`` are fields of :class:`baroreflex.synthetic.SyntheticConfig`, e.g.
    ``duration_s=600, fs_hz=5, noise_bpm=1.0, beats=True``.
    """
    from baroreflex.synthetic import SyntheticConfig, generate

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
    from baroreflex.calibration import calibrate as _calibrate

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
    from baroreflex.config import override
    from baroreflex.pipeline import build_config, estimate_recording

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
    from baroreflex.algebraic_inverse import AlgebraicConfig
    from baroreflex.left_inverse import admissibility_report
    from baroreflex.preprocess import filter_heart_rate

    if not isinstance(recording, Recording):
        recording = read_recording(recording)
    cfg = AlgebraicConfig()
    f = filter_heart_rate(recording, cfg.preprocess)
    return admissibility_report(f.t, f.H, f.dH, params or Parameters(), margins or cfg.margins)


def ingest(source, *, fs: float = 5.0) -> list[tuple[Recording, dict]]:
    """Real recordings (LabChart, CRSIDLab, WFDB, Empatica, beat CSVs: a file or a folder) ->
    (Recording on a uniform ``fs`` [Hz] grid, extraction report) pairs."""
    from baroreflex.ingest import ingest as _ingest
    from baroreflex.readers import read_sources

    return [_ingest(raw, fs) for raw in read_sources(source)]


def train(recordings, *, params: Parameters | None = None, progress: bool = True,
          **config_overrides):
    """A PIISNE trained on ``recordings`` (``config_overrides``: fields of
    ``neural.train.PIISNEConfig``); pass it as ``method=`` to :func:`estimate`."""
    from baroreflex.config import override
    from neural.estimator import PIISNE
    from neural.train import PIISNEConfig

    cfg = override(PIISNEConfig(), **config_overrides)
    return PIISNE(cfg, params).fit(list(recordings), progress=progress)


def compare(recordings, out, *, methods=None, params: Parameters | None = None, **options):
    """Every method on the same recordings, with a report in ``out`` (``baroinv compare``).
    Returns the aggregated result."""
    from comparisons import benchmark

    kwargs = {"methods": methods} if methods is not None else {}
    return benchmark.compare(list(recordings), out, params=params, **kwargs, **options)


def validate_bp(recordings, out, *, method: str = "ocp", **options):
    """P against measured MAP after calibration (``baroinv validate-bp``)."""
    from comparisons.validate_bp import validate

    return validate(list(recordings), out, method=method, **options)


def stability(out, *, params: Parameters | None = None, **options):
    """The stability-constant study (``baroinv stability``): sweep, sensitivity, checks."""
    from comparisons.stability_study import StudyConfig, run

    return run(out, StudyConfig(**options), params or Parameters())


def __getattr__(name):
    if name == "PIISNE":  # imports PyTorch, so only on first use
        from neural.estimator import PIISNE

        return PIISNE
    raise AttributeError(f"module 'baroinv' has no attribute {name!r}")
