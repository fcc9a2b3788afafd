"""Cross-subject evaluation of PIISNE (paper section VIII.B) and the L_ID ablation (IX.A).

One model per recording ("source key", trained on its first ``train_samples``), evaluated on
the full series of every recording ("target key"). Writes, in ``out``:

    models/<source>.pt                 the checkpoints
    cross_long.csv                     one row per (source, target, variable): SMAPE, NRMSE,
                                       fraction of target samples outside the source's H range;
                                       the reference methods (``references``: the shipped
                                       amortized network and the static formula by default)
                                       are sources too, applied to every target as they are
    cross_<metric>_<variable>.csv      matrices, rows = targets, columns = sources
    heatmap_<metric>_<variable>.png    the matrices as heatmaps
    violins_nrmse_<variable>.png       per-source distributions over the other targets
    best_offdiag.png, worst_offdiag.png  H_hat vs H, P_hat and P_sp_hat, and KDEs of the
                                       LF (0.04-0.15 Hz) / HF (0.15-0.4 Hz) band energies
    failures.csv                       sources whose training collapsed
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
from baroinv.baroreflex.data.atomic import atomic_path
from baroinv.baroreflex.data.recording import Recording
from baroinv.baroreflex.run.batch import TaskResult, run_batch
from baroinv.baroreflex.run.pipeline import build_config, estimate_recording

LF, HF = (0.04, 0.15), (0.15, 0.4)


def _train_task(rec: Recording, cfg_dict: dict, params_dict: dict, path: str) -> TaskResult:
    from baroinv.baroreflex.config import from_mapping
    from baroinv.baroreflex.model.parameters import Parameters
    from baroinv.neural.estimator import PIISNE
    from baroinv.neural.train import PIISNEConfig, TrainingCollapsed

    cfg = from_mapping(PIISNEConfig, cfg_dict)
    try:
        model = PIISNE(cfg, Parameters.from_dict(params_dict)).fit(rec, progress=False)
    except TrainingCollapsed as err:
        return TaskResult(rec.name, "failed", str(err))
    model.save(path)
    return TaskResult(rec.name, "done", "", {"seconds": model.info["seconds"]})


def band_energies(t, x, window_s: float = 60.0) -> tuple[np.ndarray, np.ndarray]:
    """LF and HF band energy of ``x`` in sliding windows (50 % overlap, Welch per window)."""
    from scipy.signal import welch

    fs = 1.0 / float(np.median(np.diff(t)))
    n = int(window_s * fs)
    lf, hf = [], []
    for a in range(0, max(1, x.size - n + 1), max(1, n // 2)):
        seg = x[a:a + n]
        if seg.size < n // 2:
            break
        f, pxx = welch(seg - seg.mean(), fs=fs, nperseg=min(seg.size, n))
        df = f[1] - f[0] if f.size > 1 else 1.0
        lf.append(pxx[(f >= LF[0]) & (f < LF[1])].sum() * df)
        hf.append(pxx[(f >= HF[0]) & (f < HF[1])].sum() * df)
    return np.array(lf), np.array(hf)


#: methods evaluated beside the per-recording models: no training on the targets
REFERENCES = ("piisne_amortized", "static")


def reference_rows(recordings: list[Recording], params, references=REFERENCES) -> list[dict]:
    """Rows of ``cross_long.csv`` for registered methods applied to every recording with
    their defaults (source = the method's name)."""
    rows = []
    for name in references:
        for tgt in recordings:
            est = estimate_recording(tgt, name, params=params)
            if est.ok:
                rows += score_rows(name, tgt, est, float("nan"))
    return rows


def score_rows(source: str, target: Recording, est, outside: float) -> list[dict]:
    """One ``cross_long.csv`` row per scored variable of ``est`` on ``target``."""
    from baroinv.baroreflex.estimators.metrics import score_estimate

    return [{"source": source, "target": target.name, "variable": var, "smape": m["smape"],
             "nrmse": m["nrmse"], "outside_training_range": outside}
            for var, m in score_estimate(target, est).items()]


def cross_eval(recordings: list[Recording], cfg, params, out, jobs: int = 2,
               progress: bool = True, references=REFERENCES) -> dict:
    out = Path(out)
    (out / "models").mkdir(parents=True, exist_ok=True)
    tasks = [(r.name, (r, cfg.to_dict(), params.to_dict(), str(out / "models" / f"{r.name}.pt")))
             for r in recordings]
    summary = run_batch(_train_task, tasks, jobs=jobs, progress=progress,
                        desc="train (one model per source)")
    trained = [r for r, res in zip(recordings, summary.results, strict=True) if not res.failed]
    rows = []
    for src in trained:  # each source's network is the piisne method's weights
        config = build_config("piisne", files={"weights": str(out / "models" / f"{src.name}.pt")},
                              device="cpu")
        for tgt in recordings:
            est = estimate_recording(tgt, "piisne", config=config)
            rows += score_rows(src.name, tgt, est,
                               est.extra["frac_outside_training_H_range"])
    rows += reference_rows(recordings, params, references)
    _write_rows(out / "cross_long.csv", rows)
    _write_rows(out / "failures.csv", [{"source": r.name, "message": r.message}
                                       for r in summary.failures] or
                [{"source": "", "message": ""}])
    names = [r.name for r in recordings]
    sources = [r.name for r in trained]
    columns = sources + [m for m in references if any(r["source"] == m for r in rows)]
    variables = sorted({r["variable"] for r in rows}, key=["H", "P", "Psp"].index)
    matrices = {}
    for var in variables:
        for metric in ("nrmse", "smape"):
            M = np.full((len(names), len(columns)), np.nan)
            for r in rows:
                if r["variable"] == var:
                    M[names.index(r["target"]), columns.index(r["source"])] = r[metric]
            matrices[(metric, var)] = M
            _write_matrix(out / f"cross_{metric}_{var}.csv", M, names, columns)
    if rows:
        from baroinv.comparisons.studies import cross_figures as figs

        for (metric, var), M in matrices.items():
            figs.heatmap(out / f"heatmap_{metric}_{var}.png", M, names, columns,
                         f"{metric.upper()} of {var}: model (column) on recording (row)")
        for var in variables:
            figs.violins(out / f"violins_nrmse_{var}.png", matrices[("nrmse", var)], names,
                         columns, var)
        trained_part = matrices[("nrmse", "H")][:, : len(sources)]
        best, worst = _extreme_offdiag(trained_part, names, sources)
        by_name = {r.name: r for r in recordings}
        for label, pair in (("best", best), ("worst", worst)):
            if pair is None:
                continue
            tgt = by_name[pair[1]]
            weights = str(out / "models" / f"{pair[0]}.pt")
            est = estimate_recording(tgt, "piisne", config=build_config(
                "piisne", files={"weights": weights}, device="cpu"))
            figs.offdiag(out / f"{label}_offdiag.png", tgt, est, pair, label, band_energies)
    return {"rows": rows, "failures": [r.name for r in summary.failures],
            "sources": sources, "columns": columns, "targets": names, "matrices": matrices,
            "train_seconds": [r.info.get("seconds") for r in summary.results if not r.failed]}


def _extreme_offdiag(M, names, sources):
    best = worst = None
    lo, hi = np.inf, -np.inf
    for j, s in enumerate(sources):
        for i, t in enumerate(names):
            if t == s or np.isnan(M[i, j]):
                continue
            if M[i, j] < lo:
                lo, best = M[i, j], (s, t)
            if M[i, j] > hi:
                hi, worst = M[i, j], (s, t)
    return best, worst


def _write_rows(path, rows):
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=list(rows[0]) if rows else ["empty"],
                           lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({k: f"{v:.6g}" if isinstance(v, float) else v for k, v in r.items()})


def _write_matrix(path, M, rows, cols):
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.writer(fh, lineterminator="\n")
        w.writerow(["target\\source", *cols])
        for name, line in zip(rows, M, strict=True):
            w.writerow([name, *("" if np.isnan(v) else f"{v:.6g}" for v in line)])
