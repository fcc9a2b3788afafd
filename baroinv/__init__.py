"""baroinv: reconstruct arterial pressure and the baroreflex set-point from heart rate.

The Python API, for notebooks; the ``baroinv`` command line calls the same functions::

    import baroinv

    rec = baroinv.simulate(1, seed=3, duration_s=300, noise_bpm=1.0)[0]
    est = baroinv.estimate(rec, method="ocp")
    print(est.status, est.message)
    df = est.to_frame()                  # pandas, indexed by t [s]
    fig = baroinv.plot(est, recording=rec)   # inline in a notebook
    baroinv.save(est, "results")             # <name>.csv + <name>.json
    print(baroinv.cite())                    # the paper and the software, to cite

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

from baroinv.baroreflex.data.recording import Recording, RecordingError, RecordingWarning
from baroinv.baroreflex.estimators.registry import Method
from baroinv.baroreflex.estimators.result import Estimate, Flag, Status
from baroinv.baroreflex.model.left_inverse import Margins
from baroinv.baroreflex.model.parameters import Parameters
from baroinv.baroreflex.run.calibration import Calibration

__version__ = "0.2.0"

__all__ = [
    "Calibration", "Estimate", "Flag", "Margins", "Method", "Parameters", "Recording",
    "RecordingError", "RecordingWarning", "Status", "PIISNE", "__version__", "calibrate",
    "check", "cite", "compare", "estimate", "ingest", "load_estimate", "methods", "plot",
    "read_recording", "register_method", "save", "simulate", "stability", "train",
    "unregister_method", "validate_bp",
]


def _parameters(params, where: str = "params") -> Parameters | None:
    """``params`` checked: None or a :class:`Parameters` (a TypeError naming the argument)."""
    if params is None or isinstance(params, Parameters):
        return params
    hint = " (Parameters(**d) builds one from a dict)" if isinstance(params, dict) else ""
    raise TypeError(f"{where}: expected a baroinv.Parameters or None, not "
                    f"{type(params).__name__}{hint}")


def methods() -> list[str]:
    """Returns the names of the registered estimators (``method=`` of :func:`estimate`)."""
    from baroinv.baroreflex.estimators import registry

    return registry.names()


def save(est: Estimate, outdir, name: str | None = None):
    """Write ``est`` as ``<outdir>/<name>.csv`` and ``<name>.json``, as the CLI does (``name``
    defaults to the recording's). Returns the two paths."""
    from baroinv.baroreflex.run.estimate_files import save_estimate

    return save_estimate(est, outdir, name)


def load_estimate(outdir, name: str) -> Estimate:
    """Returns the :class:`Estimate` that :func:`save` (or ``baroinv solve``) wrote as
    ``<outdir>/<name>.csv`` + ``<name>.json``."""
    from baroinv.baroreflex.run.estimate_files import read_estimate

    return read_estimate(outdir, name)


def register_method(method: Method, *, replace: bool = False) -> Method:
    """Add ``method`` to the registry, so ``estimate(rec, method.name)`` and the commands find
    it (``replace=True`` overwrites a name). Returns ``method``."""
    from baroinv.baroreflex.estimators.registry import register

    return register(method, replace=replace)


def unregister_method(name: str) -> None:
    """Remove a method added with :func:`register_method` (built-in methods stay: a
    ``ValueError``). Returns None."""
    from baroinv.baroreflex.estimators.registry import unregister

    unregister(name)


def plot(est, *, recording: Recording | None = None, ax=None, events=None):
    """Figure of H, P, P_sp and s for one estimate or a list of them (with ``recording``'s
    measured H and truth where it has them); ``ax``: four axes to draw into. Returns the
    figure and never changes the matplotlib backend, so it shows inline in a notebook."""
    from baroinv.baroreflex.run.plotting import plot_estimates

    ests = list(est) if isinstance(est, list | tuple) else [est]
    return plot_estimates(ests, recording, axes=ax, interactive=ax is None, events=events)


def read_recording(source, *, name: str | None = None) -> Recording:
    """Returns a validated :class:`Recording` from a recording CSV path, a pandas DataFrame
    (columns or index ``t`` [s], ``H`` [bpm], optional ``P``, ``Psp`` [mmHg]) or a ``(t, H)``
    pair.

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
    """Returns a list of ``n`` synthetic :class:`Recording` s with ground truth P and Psp
    (paper VIII.C generator).

    ``options`` are fields of :class:`baroinv.baroreflex.data.synthetic.SyntheticConfig`, e.g.
    ``duration_s=600, fs_hz=5, noise_bpm=1.0, beats=True``.
    """
    from baroinv.baroreflex.data.synthetic import SyntheticConfig, generate

    params = _parameters(params)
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

    return _calibrate(recording, _parameters(params) or Parameters(),
                      Calibration(mode, window_s), reference=reference)


def estimate(recording, method="ocp", *, params: Parameters | None = None,
             calibrate: str | Calibration | None = None, reference=None, config=None,
             band: float | None = None, **config_overrides) -> Estimate:
    """Reconstruct P and P_sp of ``recording`` (a Recording, or anything
    :func:`read_recording` takes).

    Args:
        method: a name from :func:`methods`, or a fitted estimator (e.g. a trained
            :class:`PIISNE`).
        params: model parameters (nominal when None).
        calibrate: "rest" or "bp" (see :func:`calibrate`), applied before estimating.
        config: the method's config object; ``config_overrides`` set its fields by name,
            e.g. ``estimate(rec, "ocp", lam=0.1, P_min=None)``.
        band: the level of the central credible band of P and P_sp (e.g. 0.5, 0.9; 0 turns
            it off; None keeps the method's default), as ``--band`` on the command line; a
            ``ValueError`` for a method that computes no band.
    Returns an :class:`Estimate`; failure is data: ``est.status`` is ``Status.FAILED`` and
    ``est.message`` says why. A recording whose rate or duration breaks the estimators'
    assumptions is still estimated, with a :class:`RecordingWarning` saying which
    (:meth:`Recording.assumption_problems`).
    """
    from baroinv.baroreflex.config import override
    from baroinv.baroreflex.run.pipeline import build_config, estimate_recording

    if not isinstance(recording, Recording):
        recording = read_recording(recording)
    if band is not None:
        config_overrides = {**config_overrides, "level": _band_level(method, band,
                                                                    config_overrides)}
    params = _parameters(params)
    if not (calibrate is None or isinstance(calibrate, str | Calibration)):
        raise TypeError(f"calibrate: expected 'rest', 'bp', a baroinv.Calibration or None, not "
                        f"{type(calibrate).__name__}")
    cal = Calibration(calibrate) if isinstance(calibrate, str) else calibrate
    recording.warn_assumptions(
        calibration_window_s=cal.window_s if cal is not None and cal.mode != "none" else None,
        stacklevel=2)
    if isinstance(method, str):
        from baroinv.baroreflex.estimators import registry

        expected = registry.get(method).config_class
        if config is not None and not isinstance(config, expected):
            raise TypeError(f"config: method {method!r} needs its {expected.__name__}, not a "
                            f"{type(config).__name__}")
        cfg = override(config, **config_overrides) if config is not None else \
            build_config(method, **config_overrides)
    else:
        if config_overrides:
            raise ValueError("config overrides apply to registered methods, not to a fitted "
                             "estimator")
        cfg = config
    return estimate_recording(recording, method, params=params, config=cfg,
                              calibration=calibrate, reference=reference)


def _band_level(method, band, overrides: dict) -> float:
    """``band`` checked: a level in [0, 1) for a registered method that computes a band."""
    import numbers

    from baroinv.baroreflex.config import has_setting
    from baroinv.baroreflex.estimators import registry

    if not isinstance(method, str):
        raise ValueError("band= applies to a registered method with a credible band, not to a "
                         f"fitted {type(method).__name__}")
    with_band = [n for n in registry.names() if has_setting(registry.get(n).config_class,
                                                            "level")]
    if not has_setting(registry.get(method).config_class, "level"):
        raise ValueError(f"band=: method {method!r} computes no credible band (these do: "
                         f"{', '.join(with_band)})")
    if "level" in overrides:
        raise ValueError("give the band's level once: band= or level=, not both")
    if isinstance(band, bool) or not isinstance(band, numbers.Real) \
            or not 0.0 <= band < 1.0:
        raise ValueError(f"band= is the band's level, in [0, 1) (0 turns it off), not {band!r}")
    return float(band)


def check(recording, *, params: Parameters | None = None, margins: Margins | None = None):
    """Returns the left-invertibility report (an ``AdmissibilityReport``: C_LI, A_stab,
    the longest violating runs) of a recording's filtered heart rate."""
    from baroinv.baroreflex.estimators.algebraic import AlgebraicConfig
    from baroinv.baroreflex.estimators.preprocess import filter_heart_rate
    from baroinv.baroreflex.model.left_inverse import admissibility_report

    if not isinstance(recording, Recording):
        recording = read_recording(recording)
    cfg = AlgebraicConfig()
    f = filter_heart_rate(recording, cfg.preprocess)
    return admissibility_report(f.t, f.H, f.dH, _parameters(params) or Parameters(),
                                margins or cfg.margins)


def ingest(source, *, fs: float = 5.0) -> list[tuple[Recording, dict]]:
    """Read real recordings (LabChart, CRSIDLab, WFDB, Empatica, beat CSVs: a file or a
    folder) and put each on a uniform ``fs`` [Hz] grid.

    Returns a list of ``(Recording, report)`` pairs, one per recording found: the report is a
    dict saying what was extracted and dropped (source, format, ``fs_hz``, beats found and
    rejected as implausible, the longest gap, the protocol events). Nothing is written;
    ``baroinv ingest`` writes the same as CSVs.
    """
    from baroinv.baroreflex.data.readers import read_sources
    from baroinv.baroreflex.run.ingest import ingest as _ingest

    return [_ingest(raw, fs) for raw in read_sources(source)]


def train(recordings, *, params: Parameters | None = None, progress: bool = True,
          **config_overrides):
    """Returns a :class:`PIISNE` trained on ``recordings`` (``config_overrides``: fields of
    ``baroinv.neural.train.PIISNEConfig``); pass it as ``method=`` to :func:`estimate`.
    Training runs in this process (no worker processes)."""
    from baroinv.baroreflex.config import override
    from baroinv.neural.estimator import PIISNE
    from baroinv.neural.train import PIISNEConfig

    cfg = override(PIISNEConfig(), **config_overrides)
    return PIISNE(cfg, _parameters(params)).fit(list(recordings), progress=progress)


def compare(recordings, out, *, methods=None, params: Parameters | None = None, jobs: int = 0,
            **options) -> dict:
    """Every method on the same recordings, with a report in ``out`` (``baroinv compare``):
    ``report.md``, ``metrics.csv``, ``metrics.json`` and the estimates under
    ``out/estimates/<method>/``.

    ``jobs``: 0 (the default) runs every task in this process, one after the other, so a
    plain script needs no ``if __name__ == "__main__"`` guard; N > 0 uses N worker processes
    (then the calling script must have that guard). ``options``: the other arguments of
    ``baroinv.comparisons.studies.benchmark.compare`` (``band``, ``calibrate``, ``force``, ...).

    Returns the dict written to ``metrics.json``: ``rows`` (one dict per method and recording:
    its scores, e.g. ``Psp_smape``, or ``failed``), ``aggregate`` (per method), ``scenarios``
    (the per-scenario study, empty without scenario recordings), ``failures`` (task and
    one-line message), ``calibration``, ``scored_on``, ``smo_gains`` and ``weights``.
    """
    from baroinv.comparisons.studies import benchmark

    kwargs = {"methods": methods} if methods is not None else {}
    return benchmark.compare(list(recordings), out, params=_parameters(params), jobs=jobs,
                             **kwargs,
                             **options)


def validate_bp(recordings, out, *, method: str = "ocp", **options):
    """P against measured MAP after calibration (``baroinv validate-bp``), in this process:
    ``validation.csv``, ``validation.md`` and figures in ``out``.

    Returns the rows of ``validation.csv`` (dicts: recording, variant, method, status, the
    agreement with the measured MAP, and a pooled row per variant); an empty list, with
    nothing written, when no recording has a measured P.
    """
    from baroinv.comparisons.studies.validate_bp import validate

    return validate(list(recordings), out, method=method, **options)


def stability(out, *, params: Parameters | None = None, **options):
    """The stability-constant study (``baroinv stability``): sweep, sensitivity, checks,
    written as CSVs and PNGs into ``out``.

    Returns the summary dict: ``grid_min``, ``operating_point`` (the recommended eps_sat,
    eps_deg and C_H), ``bounds``, ``sensitivity``, ``empirical`` (the bound against actual
    trajectory pairs) and the grid's checks.
    """
    from baroinv.comparisons.studies.stability_study import StudyConfig, run

    return run(out, StudyConfig(**options), _parameters(params) or Parameters())


# The citation, kept in the package (the paper's source and CITATION.cff are not installed);
# tests/test_api_rough_edges.py holds it to CITATION.cff.
_PAPER_TITLE = ("From Well-Posed Inversion to Learning Design: Physics-Informed Neural "
                "Estimation for Autonomic Regulation")
_PAPER_AUTHORS = (("Sara Nour", "Sadoun"), ("Giuseppe Alessio", "D'Inverno"),
                  ("François", "Cottin"), ("Arnaud", "Boutin"),
                  ("Taous-Meriem", "Laleg-Kirati"))
_SOFTWARE_TITLE = ("baroinv: reconstructing arterial pressure and the baroreflex set-point "
                   "from heart rate")
_SOFTWARE_AUTHORS = "The baroinv developers"
_SOFTWARE_RELEASED = "2026-12-13"
_SOFTWARE_LICENSE = "MIT"


def cite(style: str = "text", *, print_it: bool = False) -> str:
    """The citation of the paper whose model, left-inverse, stability analysis and neural
    estimator baroinv implements, and of the software itself.

    ``style``: "text" (two plain-text references) or "bibtex" (two entries). Returns the
    citation as a string; ``print_it=True`` also prints it.
    """
    names = [f"{given} {family}" for given, family in _PAPER_AUTHORS]
    if style == "text":
        authors = ", ".join(names[:-1]) + " and " + names[-1]
        text = (f"{authors}. {_PAPER_TITLE}.\n"
                f"{_SOFTWARE_AUTHORS}. {_SOFTWARE_TITLE}. Software, version {__version__} "
                f"(released {_SOFTWARE_RELEASED}), {_SOFTWARE_LICENSE} license.")
    elif style == "bibtex":
        bib_authors = " and ".join(f"{family}, {given}" for given, family in _PAPER_AUTHORS)
        text = (f"@misc{{sadoun_piisne,\n  author = {{{bib_authors}}},\n"
                f"  title = {{{_PAPER_TITLE}}}\n}}\n"
                f"@misc{{baroinv,\n  author = {{{{{_SOFTWARE_AUTHORS}}}}},\n"
                f"  title = {{{_SOFTWARE_TITLE}}},\n  version = {{{__version__}}},\n"
                f"  year = {{{_SOFTWARE_RELEASED[:4]}}},\n  note = {{Software, "
                f"{_SOFTWARE_LICENSE} license}}\n}}")
    else:
        raise ValueError(f"cite: style must be 'text' or 'bibtex', not {style!r}")
    if print_it:
        print(text)
    return text


def __getattr__(name):
    if name == "PIISNE":  # imports PyTorch, so only on first use
        from baroinv.neural.estimator import PIISNE

        return PIISNE
    raise AttributeError(f"module 'baroinv' has no attribute {name!r}")
