"""``baroinv compare``: every estimator on the same recordings, one report.

Every method goes through the pipeline ``baroinv solve`` and ``baroinv.estimate`` use
(:func:`baroinv.baroreflex.run.pipeline.estimate_recording`), with its config built the same
way; the report code never special-cases a method. Results are cached under
``DIR/estimates/<method>/`` so a rerun resumes; one is reused only when its key
(:func:`baroinv.baroreflex.run.pipeline.reuse_key`: method, config, parameters, files by
content, recording content) matches. Methods that train within each recording
(``piisne_per_recording``, ``piisne_no_li``: on its first half) say so in the estimate, and
then every method is scored on the samples after it (the same samples for all); otherwise on
the whole recording (trimmed as in :mod:`baroinv.baroreflex.estimators.metrics`). The SMO
without ``--gains`` is calibrated jointly on the inputs first.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from baroinv.baroreflex.data.atomic import write_text_atomic
from baroinv.baroreflex.data.recording import Recording
from baroinv.baroreflex.estimators import registry
from baroinv.baroreflex.estimators.metrics import score
from baroinv.baroreflex.model.parameters import Parameters
from baroinv.baroreflex.run.batch import TaskResult, run_batch
from baroinv.baroreflex.run.estimate_files import estimate_paths, read_estimate, write_estimate
from baroinv.baroreflex.run.pipeline import build_config, estimate_recording, reuse_key
from baroinv.baroreflex.run.result_key import recording_sha256, stored_key
from baroinv.comparisons.studies.band_report import band_row, band_section

PAPER_TABLE3 = {"H": "0.04 ± 0.02", "P": "0.046 ± 0.03", "Psp": "0.1 ± 0.05"}  # PIISNE SMAPE
#: Optional: PIISNE trained without L_ID (the ablation of paper section IX.A).
ABLATION = "piisne_no_li"
PER_RECORDING = "piisne_per_recording"


def recording_params(rec: Recording, params: Parameters, window_s: float) -> Parameters:
    """Calibrated parameters for ``rec``: bp where it has a measured P, else rest."""
    from baroinv.baroreflex.run.calibration import Calibration, calibrate

    mode = "bp" if rec.P is not None else "rest"
    return calibrate(rec, params, Calibration(mode, window_s))[0]


def run_method(method: str, rec: Recording, setup: dict, config=None):
    """The single call every method goes through: the pipeline that ``solve`` and
    ``baroinv.estimate`` use (segments, estimate, honest levels, bands), with the method's
    config (default: :func:`method_config`)."""
    return estimate_recording(rec, method, params=_params_for(rec, setup),
                              config=config or method_config(method, setup))


def method_config(method: str, setup: dict):
    """The config from the method's TOML table, its declared files and the band level."""
    return build_config(method, setup.get("tables", {}).get(registry.get(method).section),
                        files=setup["files"], band=setup.get("band"))


def _params_for(rec: Recording, setup: dict) -> Parameters:
    return setup["params_by_recording"].get(rec.name, setup["params"])


def _task(method, rec, setup, outdir) -> TaskResult:
    _, json_path = estimate_paths(outdir, rec.name)
    config = method_config(method, setup)  # built once: for the key and for the estimate
    key = reuse_key(method, config, _params_for(rec, setup).to_dict(), recording_sha256(rec))
    if stored_key(json_path) == key:
        return TaskResult(f"{method}/{rec.name}", "skipped")
    est = run_method(method, rec, setup, config)
    if not est.ok:
        return TaskResult(f"{method}/{rec.name}", "failed", est.message)
    est.extra["result_key"] = key
    write_estimate(est, outdir, rec.name)
    return TaskResult(f"{method}/{rec.name}", "done")


def compare(recordings, out, methods=None, weights=None, gains=None, params=None,
            jobs=2, progress=True, force=False, calibrate: bool = False,
            calibration_window: float = 60.0, oracle: bool = True,
            band: float | None = None, tables: dict | None = None) -> dict:
    """Run ``methods`` (default :func:`default_methods`) on ``recordings`` and write the report
    into ``out``; returns the result dict also written to ``metrics.json`` (rows per method
    and recording, the aggregate, the scenario section, failures).

    Every estimate goes through the pipeline ``solve`` uses, so a method means the same here
    as there (``piisne``: the shipped network, or ``weights``). ``weights`` / ``gains``: the
    files of the methods that declare them; ``tables``: TOML tables by section (``--config``).
    When a method trains on part of each recording (``extra["trained_on_s"]``, e.g.
    ``piisne_per_recording``) every method is scored on the samples after that part.

    Recordings of a scenario folder (metadata ``scenario``, from its manifest) also get the
    per-scenario section: each method's default next to its oracle-tuned setting and, for
    ``mismatch``, with the true parameters (``comparisons/studies/scenario_study.py``; ``oracle``
    False skips it). ``band``: the credible-band level of the methods that have one (their
    default when None); coverage and width are tabulated per method and scenario."""
    from baroinv.baroreflex.estimators import smo

    methods = tuple(default_methods() if methods is None else methods)
    p = params or Parameters()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    gains_info = None
    if "smo" in methods and not gains:
        g, gains_info = smo.calibrate_gains(recordings, p)
        gains = str(out / "smo_gains.json")
        smo.save_gains(gains, g, gains_info)
    by_recording = ({r.name: recording_params(r, p, calibration_window) for r in recordings}
                    if calibrate else {})  # once per recording, shared by every method
    setup = {"params": p, "files": {"weights": weights, "gains": gains},
             "params_by_recording": by_recording, "band": band, "tables": dict(tables or {})}
    tasks = []
    for m in methods:
        d = out / "estimates" / m
        if force:
            for f in d.glob("*"):
                f.unlink()
        tasks += [(f"{m}/{r.name}", (m, r, setup, d)) for r in recordings]
    summary = run_batch(_task, tasks, jobs=jobs, progress=progress, desc="compare")
    failed = {res.name for res in summary.failures}  # an older result left there is not used
    ests = {}
    for m in methods:
        for r in recordings:
            d = out / "estimates" / m
            if f"{m}/{r.name}" not in failed and estimate_paths(d, r.name)[1].exists():
                ests[m, r.name] = read_estimate(d, r.name)
    trained_until = _trained_until(ests)
    rows = []
    for m in methods:
        for r in recordings:
            est = ests.get((m, r.name))
            if est is None:
                rows.append({"method": m, "recording": r.name, "failed": True})
                continue
            row = {"method": m, "recording": r.name, "failed": False,
                   "seconds": est.seconds}
            row |= _scores(r, est, trained_until.get(r.name),
                           calibration_window if calibrate else 0.0)
            row |= band_row(est, r)
            if m == "smo":
                row |= smo.physiology_report(est, None if r.Psp is None else
                                             np.interp(est.t, r.t, r.Psp))
            rows.append(row)
    scenarios = _scenario_study(recordings, methods, out, setup, jobs, progress) \
        if oracle else {}
    result = {"rows": rows, "aggregate": _aggregate(rows, methods), "scenarios": scenarios,
              "calibration": (f"H0, DeltaV per recording: bp on the first "
                              f"{calibration_window:g} s of measured P where present, else rest"
                              if calibrate else "none (nominal parameters)"),
              "failures": [{"task": f.name, "message": f.message} for f in summary.failures],
              "smo_gains": json.loads(Path(gains).read_text()) if gains else None,
              "weights": weights,
              "scored_on": ("samples after the span a per-recording method trained on"
                            if trained_until else "whole recording (trimmed)")}
    _write_outputs(out, recordings, methods, result)
    return result


def _scenario_study(recordings, methods, out, setup, jobs, progress) -> dict:
    from baroinv.comparisons.studies.scenario_study import STUDY_METHODS, aggregate, study_task

    tasks = []
    for r in recordings:
        if "scenario" not in r.metadata or r.Psp is None:
            continue
        params = _params_for(r, setup)
        for m in (m for m in methods if m in STUDY_METHODS):
            d = out / "estimates" / m
            est = read_estimate(d, r.name) if estimate_paths(d, r.name)[1].exists() else None
            if est is not None and est.params != params.to_dict():
                est = None
            tasks.append((f"{m}/{r.name}", (r, m, params, True, est)))
    if not tasks:
        return {}
    summary = run_batch(study_task, tasks, jobs=jobs, progress=progress, desc="oracle grids")
    rows = [row for res in summary.results for row in res.info.get("rows", [])]
    return {"aggregate": aggregate(rows), "rows": rows,
            "failures": [{"task": f.name, "message": f.message} for f in summary.failures]}


def default_methods() -> tuple[str, ...]:
    """Every registered method but the L_ID ablation (asked for by name)."""
    return tuple(m for m in registry.names() if m != ABLATION)


#: the default of ``--methods`` (every method registered when the study was imported)
METHODS = default_methods()


def _trained_until(ests: dict) -> dict[str, float]:
    """Per recording, the end [s] of the longest span a method trained on (none: absent)."""
    until: dict[str, float] = {}
    for (_, name), est in ests.items():
        span = est.extra.get("trained_on_s")
        if span:
            until[name] = max(until.get(name, -np.inf), float(span[1]))
    return until


def _scores(rec, est, trained_until: float | None = None, skip_s: float = 0.0) -> dict:
    out = {}
    t = est.t
    mask = t > trained_until if trained_until is not None else np.ones(t.size, bool)
    mask &= t >= t[0] + skip_s  # never score the calibration window
    for v in ("H", "P", "Psp"):
        truth = getattr(rec, v)
        if truth is None:
            continue
        s = score(t[mask], np.interp(t[mask], rec.t, truth), getattr(est, v)[mask])
        for k in ("smape", "nrmse", "constant_smape", "constant_nrmse"):
            out[f"{v}_{k}"] = s[k]
    return out


def _aggregate(rows, methods) -> dict:
    agg = {}
    keys = sorted({k for r in rows for k in r if k.endswith(("smape", "nrmse"))
                   or k in ("seconds",) or k.startswith(("frac_", "Psp_total", "true_"))})
    for m in list(methods) + ["constant"]:
        src = [r for r in rows if r["method"] == (m if m != "constant" else methods[0])
               and not r["failed"]]
        a = {"n": len(src), "failed": sum(r["method"] == m and r["failed"] for r in rows)}
        for k in keys:
            if m == "constant":
                if not k.startswith(tuple(f"{v}_constant" for v in ("H", "P", "Psp"))):
                    continue
                name = k.replace("_constant", "")
            else:
                if "constant" in k:
                    continue
                name = k
            x = [r[k] for r in src if k in r]
            if x:
                a[name] = {"mean": float(np.mean(x)), "std": float(np.std(x))}
        agg[m] = a
    return agg


def _cell(a, k):
    return f"{a[k]['mean']:.4f} ± {a[k]['std']:.4f}" if k in a else "-"


def _write_outputs(out, recordings, methods, result):
    import csv

    from baroinv.baroreflex.data.atomic import atomic_path
    from baroinv.comparisons.studies import compare_figures as figs

    rows = result["rows"]
    keys = sorted({k for r in rows for k in r})
    keys = ["method", "recording"] + [k for k in keys if k not in ("method", "recording")]
    with atomic_path(out / "metrics.csv") as tmp, open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys, lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({k: (f"{r[k]:.6g}" if isinstance(r.get(k), float) else r.get(k, ""))
                        for k in keys})
    write_text_atomic(out / "metrics.json", json.dumps(result, indent=2) + "\n")
    figures = figs.all_figures(out, recordings, methods, rows)
    agg = result["aggregate"]
    lines = ["# Estimator comparison", "",
             f"{len(recordings)} recordings; scored on the {result['scored_on']}; calibration: "
             f"{result['calibration']}. SMAPE and "
             "NRMSE as mean ± std over recordings; the paper's PIISNE row is its Table 3 "
             "(simulated data, SMAPE).", "",
             "| method | SMAPE H | SMAPE P | SMAPE P_sp | NRMSE H | NRMSE P | NRMSE P_sp | "
             "seconds | failed |", "|---|---|---|---|---|---|---|---|---|"]
    for m in list(methods) + ["constant"]:
        a = agg[m]
        lines.append(f"| {m} | " + " | ".join(_cell(a, f"{v}_{k}") for k in ("smape", "nrmse")
                                                for v in ("H", "P", "Psp"))
                     + f" | {_cell(a, 'seconds')} | {a.get('failed', 0)} |")
    lines.append(f"| paper PIISNE (Table 3) | {PAPER_TABLE3['H']} | {PAPER_TABLE3['P']} | "
                 f"{PAPER_TABLE3['Psp']} | - | - | - | - | - |")
    if result["smo_gains"]:
        g = result["smo_gains"]
        a = agg.get("smo", {})
        lines += ["", "## Sliding-mode observer", "",
                  f"Gains (calibrated jointly, mean H NRMSE "
                  f"{g.get('objective_mean_H_nrmse', float('nan')):.4f}): "
                  + ", ".join(f"{k} = {v:.3g}" for k, v in g["gains"].items()), "",
                  f"Fidelity on H: NRMSE {_cell(a, 'H_nrmse')}; P_sp NRMSE "
                  f"{_cell(a, 'Psp_nrmse')}; P_sp total variation "
                  f"{_cell(a, 'Psp_total_variation_per_min')} mmHg/min against "
                  f"{_cell(a, 'true_total_variation_per_min')} in the truth; fraction of time "
                  f"outside 40-200 mmHg {_cell(a, 'frac_Psp_outside_40_200')}."]
    if ABLATION in methods and PER_RECORDING in methods:
        a, b = agg[PER_RECORDING], agg[ABLATION]
        lines += ["", "## Ablation: PIISNE with and without L_ID", "",
                  "Both trained within each recording on its first half; collapsed runs "
                  "count as failures.", "",
                  "| variant | failed / collapsed | SMAPE H | SMAPE P | SMAPE P_sp | NRMSE P_sp |",
                  "|---|---|---|---|---|---|"]
        for label, x in (("with L_ID", a), ("without L_ID", b)):
            lines.append(f"| {label} | {x.get('failed', 0)} | {_cell(x, 'H_smape')} | "
                         f"{_cell(x, 'P_smape')} | {_cell(x, 'Psp_smape')} | "
                         f"{_cell(x, 'Psp_nrmse')} |")
    if result.get("scenarios"):
        from baroinv.comparisons.studies.scenario_study import (
            ORACLE_LAMBDA_TVS,
            ORACLE_LAMBDAS,
            ORACLE_Q_PSP,
            ORACLE_RESOLUTIONS_HZ,
            ORACLE_WINDOWS_S,
        )
        from baroinv.comparisons.studies.scenario_study import table as scenario_table

        lines += ["", "## Per scenario: defaults against oracle-tuned settings", "",
                  "Every method with its defaults (data-adaptive choices; 'chosen' is the value "
                  "each chose, mean ± std), and '<method> oracle': the best point of its grid "
                  "scored against the truth per recording (algebraic/static window "
                  f"{', '.join(f'{w:g}' for w in ORACLE_WINDOWS_S)} s; ocp lambda "
                  f"{', '.join(f'{x:g}' for x in ORACLE_LAMBDAS)} crossed with lambda_tv "
                  f"{', '.join(f'{x:g}' for x in ORACLE_LAMBDA_TVS)}; ukf q_Psp "
                  f"{', '.join(f'{x:g}' for x in ORACLE_Q_PSP)} mmHg^2/s; wiener spectral "
                  f"resolution {', '.join(f'{x:g}' for x in ORACLE_RESOLUTIONS_HZ)} Hz). "
                  "'<method>@true': estimated with the recording's true (simulated) "
                  "parameters. Scored on the whole recording (trimmed). 'static' is the "
                  "quasi-static floor, 'ukf' the UKF + RTS peer, 'wiener' the linear "
                  "empirical-Bayes deconvolution (strong on small fast set-point "
                  "oscillations under white noise, weak far from one operating point and "
                  "on beat-held heart rate).", ""]
        lines += scenario_table(result["scenarios"]["aggregate"])
        for f in result["scenarios"]["failures"]:
            lines.append(f"- failed: {f['task']}: {f['message']}")
    lines += band_section(rows)
    if result["failures"]:
        lines += ["", "## Failures", ""] + [f"- {f['task']}: {f['message']}"
                                            for f in result["failures"]]
    lines += ["", "## Figures", ""]
    for f in figures:
        lines += [f"![{f.stem}]({f.name})", "", f"*{figure_caption(f.stem)}*", ""]
    write_text_atomic(out / "report.md", "\n".join(lines) + "\n")


def figure_caption(stem: str) -> str:
    """The caption of a compare figure, from its file name."""
    if stem.startswith("trajectories_"):
        return (f"Recording {stem[len('trajectories_'):]}: measured H (grey), truth or reference "
                "(black) and each method's H, P, P_sp and s, one colour per method; grey spans: "
                "outside A_stab, orange: on a bound.")
    if stem.startswith("errors_"):
        metric = stem[len("errors_"):].upper()
        return (f"{metric} of H, P and P_sp per method across the recordings (log scale); the "
                "box spans the quartiles, the line is the median.")
    if stem == "accuracy_vs_compute":
        return ("Accuracy (NRMSE of P_sp, or of H without ground truth) against compute per "
                "recording, one point per recording and method.")
    return stem.replace("_", " ")
