"""One recording through one estimator: configuration, calibration, estimate.

The in-memory core shared by ``baroinv.estimate`` (notebooks) and ``baroinv solve`` (files):
both build the method's config the same way (TOML table, then named overrides), calibrate the
same way and record the calibration in the estimate.
"""

from __future__ import annotations

from dataclasses import asdict

import numpy as np
from baroinv.baroreflex.config import from_mapping, has_setting, override
from baroinv.baroreflex.data.recording import Recording
from baroinv.baroreflex.estimators import registry as methods
from baroinv.baroreflex.estimators.bands import add_parameter_uncertainty
from baroinv.baroreflex.estimators.result import Estimate, Flag, Status
from baroinv.baroreflex.model.parameters import Parameters
from baroinv.baroreflex.run.calibration import Calibration, band_H0_interval, calibrate
from baroinv.baroreflex.run.segments import estimate_in_segments

#: A "bp" calibration whose RMS residual to the pressure reference exceeds this [mmHg] is
#: flagged in the status: the model with the fitted H0 / DeltaV does not explain the reference.
CALIBRATION_RESIDUAL_LIMIT_MMHG = 10.0
NOMINAL_LEVELS_NOTE = ("levels of P and P_sp rest on nominal H0 and DeltaV (not calibrated): "
                       "use --calibrate rest (H0 from the resting heart rate), --calibrate bp "
                       "(a pressure reference) or a [params] table")


def build_config(method: str, table: dict | None = None, *, files: dict | None = None,
                 band: float | None = None, **overrides):
    """The config of registered ``method``: its TOML ``table`` (nested dicts), then the files
    it declares (``files`` maps an option of ``Method.file_options``, e.g. "weights", to a
    path; options the method does not read are ignored), then ``band`` (the credible band's
    level, for methods with one), then ``overrides`` by field name (see
    :func:`baroinv.baroreflex.config.override`). Every command and the API build a method's
    config here."""
    m = methods.get(method)
    cfg = from_mapping(m.config_class, dict(table or {}), f"[{m.section}] ")
    named = {field: (files or {})[option] for option, field in m.file_options
             if (files or {}).get(option)}
    if band is not None and has_setting(m.config_class, "level"):
        named["level"] = band
    named |= overrides
    return override(cfg, f"[{m.section}] ", **named) if named else cfg


def reuse_key(method: str, config, params: dict, input_sha256: str,
              calibration: dict | None = None, cuff: str | None = None) -> str:
    """The key under which a result of ``method`` with ``config`` may be reused
    (:mod:`baroinv.baroreflex.run.result_key`): every setting but verbosity, the parameters,
    the calibration and, by content, the files the method's config names and the cuff."""
    from baroinv.baroreflex.run.result_key import result_key

    m = methods.get(method)
    quiet = override(config, verbose=False) if has_setting(m.config_class, "verbose") else config
    files = {option: getattr(config, field, None) or None for option, field in m.file_options}
    files["cuff"] = cuff
    return result_key(method, asdict(quiet), params, input_sha256, calibration=calibration,
                      files=files)


def estimate_recording(recording: Recording, method="algebraic", *,
                       params: Parameters | None = None, config=None,
                       calibration: Calibration | str | None = None,
                       reference=None) -> Estimate:
    """Estimate P and P_sp of ``recording``.

    Args:
        method: a registered name, a :class:`~baroinv.baroreflex.estimators.registry.Method`, or a
        fitted
            estimator object with ``estimate(recording) -> Estimate`` (e.g. a trained PIISNE,
            which carries its own parameters).
        params: model parameters (nominal when None).
        config: the method's config object (its defaults when None).
        calibration: "rest", "bp" or a :class:`Calibration`; "bp" uses ``reference`` = (t [s],
            P [mmHg]) cuff readings, or the recording's own P over the calibration window.
    Returns the Estimate; with a calibration, ``extra["calibration"]`` reports it. Gaps in t
    split the recording into segments estimated separately (:mod:`baroinv.baroreflex.run.segments`).
    """
    p = params or Parameters()
    if isinstance(calibration, str):
        calibration = Calibration(calibration)
    cal_info = None
    if calibration is not None and calibration.mode != "none":
        p, cal_info = calibrate(recording, p, calibration, reference=reference)
    if isinstance(method, str | methods.Method):
        m = methods.get(method) if isinstance(method, str) else method
        est = estimate_in_segments(m.estimate, recording, params=p,
                                   config=config or m.default_config())
    elif hasattr(method, "estimate"):  # a fitted network, in the registry's call shape
        if cal_info is not None:
            raise ValueError("a fitted estimator carries its own parameters: calibrate "
                             "before training, or use a registered method")
        est = estimate_in_segments(method.estimate, recording, params=params, config=config)
    else:
        raise ValueError(f"method must be a name ({', '.join(methods.names())}), a Method or "
                         f"a fitted estimator, not {type(method).__name__}")
    est.extra.setdefault("recording", recording.name)
    if cal_info is not None:
        est.extra["calibration"] = cal_info
    problems = recording.assumption_problems(
        calibration_window_s=calibration.window_s if cal_info is not None else None)
    if problems:  # estimated all the same; the result says what it rests on
        est.extra["assumption_warnings"] = problems
        est.message = "; ".join([est.message, *problems])
    given = params if isinstance(method, str | methods.Method) else getattr(method, "params",
                                                                              None)
    _honest_levels(est, recording, given, cal_info, p)
    if est.ok:
        add_parameter_uncertainty(est, p, cal_info, recording)
    return est


def _honest_levels(est: Estimate, recording: Recording, params, cal_info, p: Parameters):
    """Say in the status what the levels of P and P_sp rest on (DESIGN.md, identifiability).

    - real data (no simulated P_sp), nominal parameters, no calibration: flag NOMINAL_LEVELS;
    - a refusal because H leaves the reachable band, when calibrating H0 would bring the
      recording inside it: suggest calibrating;
    - a "bp" calibration with a residual over CALIBRATION_RESIDUAL_LIMIT_MMHG: flagged.
    """
    uncalibrated = cal_info is None and (params is None or params == Parameters())
    if not est.ok:
        lo, hi = band_H0_interval(recording, p)
        if uncalibrated and "reachable band" in est.message and lo <= hi:
            est.message += (f"; calibrating H0 (--calibrate rest or bp) would move the band "
                            f"over this recording (H0 in {lo:.0f}-{hi:.0f} bpm fits it)")
        return
    notes = []
    if uncalibrated and recording.Psp is None:
        est.flags = np.asarray(est.flags, int) | int(Flag.NOMINAL_LEVELS)
        est.extra["levels"] = "nominal parameters (uncalibrated)"
        notes.append(NOMINAL_LEVELS_NOTE)
    rms = (cal_info or {}).get("reference_rms_mmHg")
    if rms is not None and rms > CALIBRATION_RESIDUAL_LIMIT_MMHG:
        notes.append(f"calibration residual {rms:.1f} mmHg RMS exceeds "
                     f"{CALIBRATION_RESIDUAL_LIMIT_MMHG:g} mmHg: the calibrated levels are "
                     "unreliable")
    if notes:
        est.status = Status.FLAGGED
        est.message = "; ".join([est.message, *notes])


def solve_file(path, method: str, outdir, params_dict: dict, config_dict: dict, force: bool,
               plot: bool, calibration: dict | None = None, fig_format: str | None = None):
    """Solve one recording file into ``outdir`` (``baroinv solve``); a picklable task for
    worker processes and Dask, returning a :class:`baroinv.baroreflex.run.batch.TaskResult`.

    A finished result is reused only when its key (method, config, parameters, calibration,
    referenced files, input content: :mod:`baroinv.baroreflex.run.result_key`) matches, unless
    ``force``.
    ``calibration``: {"mode", "window_s", "cuff"} or None.
    """
    from pathlib import Path

    from baroinv.baroreflex.data.recording import RecordingError, read_recording_csv
    from baroinv.baroreflex.run.batch import TaskResult
    from baroinv.baroreflex.run.calibration import read_cuff_file
    from baroinv.baroreflex.run.estimate_files import estimate_paths, write_estimate
    from baroinv.baroreflex.run.result_key import recording_sha256, stored_key

    path, outdir = Path(path), Path(outdir)
    name = path.stem
    _, json_path = estimate_paths(outdir, name)
    try:
        rec = read_recording_csv(path)
    except RecordingError as err:
        return TaskResult(name, "failed", str(err))
    m = methods.get(method)
    config = from_mapping(m.config_class, config_dict, f"[{m.section}] ")
    digest = recording_sha256(rec)
    key = reuse_key(method, config, params_dict, digest, calibration=calibration,
                    cuff=(calibration or {}).get("cuff"))
    if not force and stored_key(json_path) == key:
        return TaskResult(name, "skipped", "same method, config, parameters and input")
    cal, reference = None, None
    if calibration:
        cal = Calibration(calibration["mode"], calibration["window_s"])
        if calibration.get("cuff"):
            reference = read_cuff_file(calibration["cuff"])
    try:
        est = estimate_recording(rec, method, params=Parameters.from_dict(params_dict),
                                 config=config, calibration=cal, reference=reference)
    except ValueError as err:
        return TaskResult(name, "failed", f"{path}: {err}")
    est.extra |= {"result_key": key, "input_sha256": digest}
    time_block, events = _sidecars(path)
    if time_block:
        est.extra["time"] = time_block  # absolute start time and offset, from ingest
    if not est.ok:
        return TaskResult(name, "failed", f"{path}: {est.message}")
    write_estimate(est, outdir, name)
    if plot:
        from baroinv.baroreflex.run.plotting import plot_estimates, save_figure

        save_figure(plot_estimates([est], rec, title=f"{name} ({method})", events=events),
                    outdir / f"{name}.png", fig_format)
    return TaskResult(name, "done", est.message,
                      {"seconds": est.seconds, "status": est.status, "metrics": est.metrics})


def _sidecars(path):
    """What ``baroinv ingest`` wrote beside a recording: the ``time`` block of
    ``<name>.ingest.json`` (absolute start, offset) and the events of ``<name>.events.csv``
    as (t [s], label) pairs; ({}, []) where absent or unreadable."""
    import json

    from baroinv.baroreflex.data.events import events_beside

    time_block = {}
    info = path.with_name(f"{path.stem}.ingest.json")
    if info.is_file():
        try:
            time_block = json.loads(info.read_text(encoding="utf-8")).get("time", {}) or {}
        except (OSError, ValueError, AttributeError):
            time_block = {}
    return time_block, events_beside(path)
