"""Per-scenario comparison: every method with its defaults, and each method's oracle setting.

For each recording of a scenario folder (``baroinv simulate --scenario``) every method runs
with its defaults (the data-adaptive choices included) and over its oracle grid, a documented
grid of its tuning knobs scored against the truth; the best grid point's score is the
method's "oracle-tuned" score, so the cost of the default is visible:

    algebraic, static   Savitzky-Golay window [s]   ORACLE_WINDOWS_S (window.adaptive off)
    ocp                 lambda x lambda_tv           ORACLE_LAMBDAS x ORACLE_LAMBDA_TVS
    ukf                 q_Psp [mmHg^2/s]             ORACLE_Q_PSP
    wiener              spectral resolution [Hz]     ORACLE_RESOLUTIONS_HZ

Scores are P_sp SMAPE and NRMSE (and P), trimmed as in ``baroinv.baroreflex.estimators.metrics``;
the oracle
picks the grid value of smallest P_sp SMAPE per recording. Recordings whose metadata carry
``true_params`` other than the parameters used (the ``mismatch`` scenario) are estimated
twice: with the nominal parameters and with their true ones (rows ``<method>@true``).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
from baroinv.baroreflex.config import override
from baroinv.baroreflex.estimators import registry as methods
from baroinv.baroreflex.model.parameters import Parameters

ORACLE_WINDOWS_S = (2.0, 3.2, 4.0, 5.0, 6.4, 8.0, 10.0, 12.7, 16.0, 20.0, 25.0, 32.0, 40.0)
ORACLE_LAMBDAS = (0.01, 0.03, 0.06, 0.1, 0.2, 0.3, 0.6, 1.0, 2.0, 3.0, 6.0)
#: the weight of P_sp's own total variation ("tv2+tv"; 0 is plain tv2), crossed with lambda
ORACLE_LAMBDA_TVS = (0.0, 0.1, 0.4)
ORACLE_Q_PSP = (0.125, 0.25, 0.5, 1.0, 2.0, 4.0, 8.0, 16.0, 32.0)
ORACLE_RESOLUTIONS_HZ = (0.01, 0.02, 0.05, 0.1, 0.2, 0.4)
#: smo and piisne_amortized have no oracle grid here (the SMO's gains are calibrated across
#: recordings, the network has no knob): their rows show the default only
STUDY_METHODS = ("static", "algebraic", "ocp", "ukf", "wiener", "smo", "piisne_amortized")
VARS = ("P", "Psp")


def oracle_configs(method: str):
    """(label, config) for every point of ``method``'s oracle grid."""
    base = methods.get(method).default_config()
    if method in ("algebraic", "static"):
        return [(f"window {w:g} s", override(base, adaptive=False, savgol_window_s=w))
                for w in ORACLE_WINDOWS_S]
    if method == "ocp":
        return [(f"lambda {lam:g}, lambda_tv {tv:g}", override(base, lam=lam, lam_tv=tv))
                for lam in ORACLE_LAMBDAS for tv in ORACLE_LAMBDA_TVS]
    if method == "ukf":
        return [(f"q_Psp {q:g}", replace(base, q_Psp=q)) for q in ORACLE_Q_PSP]
    if method == "wiener":
        return [(f"resolution {w:g} Hz", replace(base, smoothing_hz=w))
                for w in ORACLE_RESOLUTIONS_HZ]
    return []


def _scores(est) -> dict:
    if not est.ok:
        return {"failed": True, "message": est.message}
    out = {"failed": False, "seconds": est.seconds}
    for v in VARS:
        for k in ("smape", "nrmse"):
            out[f"{v}_{k}"] = est.metrics[v][k]
    for key in ("lam", "lam_tv", "q_Psp", "noise_bpm"):
        if key in est.extra:
            out[key] = est.extra[key]
    sm = est.extra.get("smoothing", {})
    if "savgol_window_s" in sm:
        out["window_s"] = sm["savgol_window_s"]
    return out


def study_recording(rec, method: str, params: Parameters, oracle: bool = True,
                    default_est=None) -> list[dict]:
    """Rows for one recording and method: the default (``default_est`` when already computed
    with the defaults), the oracle, and with the true parameters."""
    from baroinv.baroreflex.run.pipeline import estimate_recording

    def run(config=None, p=params):  # the pipeline every command uses
        return estimate_recording(rec, method, params=p, config=config)

    scenario = rec.metadata.get("scenario", "recordings")
    base = {"scenario": scenario, "recording": rec.name}
    est = default_est if default_est is not None else run()
    rows = [{**base, "method": method, **_scores(est)}]
    grid = oracle_configs(method) if oracle else []
    if grid:
        best = None
        for label, cfg in grid:
            s = _scores(run(cfg))
            if not s["failed"] and (best is None or s["Psp_smape"] < best["Psp_smape"]):
                best = {**s, "setting": label}
        rows.append({**base, "method": f"{method} oracle", **(best or {"failed": True})})
    true = rec.metadata.get("true_params")
    if true and Parameters(**true) != params:
        rows.append({**base, "method": f"{method}@true",
                     **_scores(run(p=Parameters(**true)))})
    return rows


def aggregate(rows: list[dict]) -> dict:
    """{scenario: {method: {key: (mean, std, n)}}} over recordings (failures counted)."""
    out: dict = {}
    for r in rows:
        out.setdefault(r["scenario"], {}).setdefault(r["method"], []).append(r)
    agg = {}
    for sc, by_method in out.items():
        agg[sc] = {}
        for meth, rs in by_method.items():
            ok = [r for r in rs if not r.get("failed")]
            a = {"n": len(ok), "failed": len(rs) - len(ok)}
            for k in ("P_smape", "P_nrmse", "Psp_smape", "Psp_nrmse", "seconds", "lam",
                      "lam_tv", "q_Psp", "window_s"):
                x = [r[k] for r in ok if k in r]
                if x:
                    a[k] = (float(np.mean(x)), float(np.std(x)))
            agg[sc][meth] = a
    return agg


def table(agg: dict) -> list[str]:
    """Markdown lines: per scenario and method, mean ± std over recordings."""
    lines = ["| scenario | method | SMAPE P_sp | NRMSE P_sp | SMAPE P | NRMSE P | "
             "default / oracle (SMAPE P_sp) | chosen | s/rec | n | failed |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]

    def cell(a, k, fmt="{:.4f}"):
        return (fmt.format(a[k][0]) + " ± " + fmt.format(a[k][1])) if k in a else "-"

    for sc, by_method in agg.items():
        for meth, a in by_method.items():
            ratio = "-"
            orc = by_method.get(f"{meth} oracle")
            if orc and "Psp_smape" in a and "Psp_smape" in orc:
                ratio = f"{a['Psp_smape'][0] / orc['Psp_smape'][0]:.2f}"
            chosen = "-"
            if not meth.endswith("oracle"):
                # the OCP's two weights, else the one knob of the method
                keys = [k for k in ("lam", "lam_tv") if k in a] or \
                    [k for k in ("q_Psp", "window_s") if k in a][:1]
                chosen = ", ".join(f"{k} {a[k][0]:.3g} ± {a[k][1]:.2g}" for k in keys) or "-"
            lines.append(f"| {sc} | {meth} | {cell(a, 'Psp_smape')} | {cell(a, 'Psp_nrmse')} | "
                         f"{cell(a, 'P_smape')} | {cell(a, 'P_nrmse')} | {ratio} | {chosen} | "
                         f"{cell(a, 'seconds', '{:.2f}')} | {a['n']} | {a['failed']} |")
    return lines


def study_task(rec, method: str, params: Parameters, oracle: bool, default_est=None):
    """``study_recording`` as a batch task (rows in ``info["rows"]``)."""
    from baroinv.baroreflex.run.batch import TaskResult

    rows = study_recording(rec, method, params, oracle, default_est)
    return TaskResult(f"{method}/{rec.name}", "done", "", {"rows": rows})


def attach_manifest(recordings, paths) -> None:
    """Give recordings read from a ``baroinv simulate`` folder their manifest metadata
    (scenario, true parameters, ...), matched by name."""
    import json
    from pathlib import Path

    entries = {}
    for folder in {Path(p).parent for p in paths}:
        manifest = folder / "manifest.json"
        if manifest.exists():
            try:
                data = json.loads(manifest.read_text(encoding="utf-8"))
                for e in data.get("recordings", []):
                    entries[e["name"]] = e
            except (OSError, ValueError, KeyError, TypeError):
                continue  # not a manifest of ours: the recordings stay as they are
    for r in recordings:
        if r.name in entries:
            r.metadata = {**entries[r.name], **r.metadata}
