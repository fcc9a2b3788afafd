"""Validation of P_hat against measured mean arterial pressure (the paper's 3CI check), reported
the way a clinician reads a blood-pressure comparison.

For each recording with a measured MAP (column P): calibrate H0 and DeltaV on the first
``window_s`` (continuous MAP) or on 3 cuff-like readings (10-s means at 10, 30 and 50 s), then
score P_hat on the rest of the recording against the measured MAP. Beside every variant: the
uncalibrated (nominal) result and the **constant at the calibration mean** (what a single cuff
reading would predict), which any dynamic estimate must beat to add information.

Metrics, on the samples after the calibration window (mmHg unless stated):

    MAD          mean absolute difference, mean |P_hat - P|
    mean diff    mean of P_hat - P (bias) and the SD of the differences, as in AAMI /
                 ISO 81060-2 (criterion: |mean| <= 5 and SD <= 8 mmHg; that standard is made
                 for cuff devices against SBP/DBP, applied here to MAP only as a reading aid)
    r changes    Pearson correlation of the changes of 10-s means (successive differences of
                 P_hat against those of P): does the estimate follow the pressure's movements?
                 Undefined (blank) for the constant.
    SMAPE, NRMSE as everywhere else in the project

Pooled rows take the scored samples of all recordings a variant solved together (MAD, mean
diff, SD), each beside the constant pooled over the same recordings. Writes ``validation.csv``,
``validation.md``, one time-series figure per recording and ``bland_altman.png`` (every
variant and the constant, all recordings).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
from baroinv.baroreflex.data.atomic import atomic_path, write_text_atomic
from baroinv.baroreflex.estimators.metrics import score
from baroinv.baroreflex.model.parameters import Parameters
from baroinv.baroreflex.run.calibration import Calibration, calibrate, cuff_readings
from baroinv.baroreflex.run.pipeline import estimate_recording
from baroinv.baroreflex.run.plotting import save_figure, subplots
from matplotlib import colormaps

CONSTANT = "constant at calibration mean"
AAMI_MEAN_MMHG, AAMI_SD_MMHG = 5.0, 8.0
CHANGE_BLOCK_S = 10.0


def _estimate(method, rec, params):
    """The pipeline every command uses; the pressure stays held out (estimators read H)."""
    return estimate_recording(rec, method, params=params)


def agreement(t, truth, estimate, block_s: float = CHANGE_BLOCK_S) -> dict:
    """MAD, mean difference, SD of differences [mmHg] and r of changes of ``block_s`` means."""
    d = estimate - truth
    out = {"mad_mmHg": float(np.mean(np.abs(d))), "mean_diff_mmHg": float(np.mean(d)),
           "sd_diff_mmHg": float(np.std(d, ddof=1)) if d.size > 1 else float("nan"),
           "r_changes": float("nan")}
    edges = np.arange(t[0], t[-1] + block_s, block_s)
    k = np.digitize(t, edges)
    blocks = [b for b in np.unique(k) if (k == b).sum() >= 2]
    if len(blocks) >= 4:
        mp = np.array([truth[k == b].mean() for b in blocks])
        me = np.array([estimate[k == b].mean() for b in blocks])
        dp, de = np.diff(mp), np.diff(me)
        scale = 1e-9 * max(1.0, float(np.max(np.abs(mp))))
        if np.std(dp) > scale and np.std(de) > scale:  # a constant has no changes
            out["r_changes"] = float(np.corrcoef(dp, de)[0, 1])
    return out


def validate(recordings, out, method: str = "ocp", window_s: float = 60.0,
             params: Parameters | None = None) -> list[dict]:
    p = params or Parameters()
    recordings = [rec for rec in recordings if rec.P is not None]
    if not recordings:
        return []  # nothing to validate; the caller says so (no empty report is written)
    window_label = f"calibrated {window_s:g} s"
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows, pairs = [], {}
    for rec in recordings:
        rest = rec.t > rec.t[0] + window_s
        if rest.sum() < 10:
            rows.append({"recording": rec.name, "variant": "-", "method": method,
                         "status": "skipped", "message": f"shorter than the {window_s:g} s "
                         "calibration window plus 10 samples"})
            continue
        t_rest, truth = rec.t[rest], rec.P[rest]
        variants = {"nominal": (p, {"mode": "none"})}
        variants[window_label] = calibrate(rec, p, Calibration("bp", window_s))
        variants["calibrated 3 cuffs"] = calibrate(
            rec, p, Calibration("bp", window_s), reference=cuff_readings(rec, [10, 30, 50]))
        fig, ax = subplots(figsize=(11, 3.5))
        ax.plot(rec.t, rec.P, color="k", lw=1, label="measured MAP")
        ax.axvspan(rec.t[0], rec.t[0] + window_s, color="0.9",
                   label=f"calibration window ({window_s:g} s)")
        const = np.full(truth.size, rec.P[~rest].mean())
        ax.plot(t_rest, const, color="0.5", lw=1, ls="--", label=CONSTANT)
        rows.append(_row(rec.name, CONSTANT, "-", "success", None, t_rest, truth, const))
        pairs.setdefault(CONSTANT, []).append((rec.name, truth, const))
        for label, (q, info) in variants.items():
            est = _estimate(method, rec, q)
            if est.ok:
                P_hat = np.interp(t_rest, est.t, est.P)
                ok = np.isfinite(P_hat)
                row = _row(rec.name, label, method, est.status, q, t_rest[ok], truth[ok],
                           P_hat[ok])
                pairs.setdefault(label, []).append((rec.name, truth[ok], P_hat[ok]))
                ax.plot(est.t, est.P, lw=1, label=f"P_hat {label}")
            else:
                row = {"recording": rec.name, "variant": label, "method": method,
                       "status": est.status, "H0_bpm": q.H0_bpm, "DeltaV": q.DeltaV,
                       "message": est.message[:160]}
            row["calibration_rms_mmHg"] = info.get("reference_rms_mmHg", float("nan"))
            rows.append(row)
        for t_ev, label in rec.metadata.get("events", []):
            ax.axvline(t_ev, color="tab:purple", lw=0.8, ls=":")
            ax.annotate(label, (t_ev, 1.0), xycoords=("data", "axes fraction"), fontsize=6,
                        rotation=90, va="top", ha="right", color="tab:purple")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("MAP [mmHg]")
        ax.set_title(f"{rec.name}: P_hat ({method}) vs measured MAP")
        ax.legend(fontsize=7, ncol=3, loc="upper left", bbox_to_anchor=(1.0, 1.0))
        save_figure(fig, out / f"{rec.name}.png")
    const_by_rec = {name: (x, y) for name, x, y in pairs.get(CONSTANT, [])}
    pooled = [_pooled(label, method, items, const_by_rec) for label, items in pairs.items()]
    rows += pooled
    _write_csv(out / "validation.csv", rows)
    if pairs:
        bland_altman(pairs, out / "bland_altman.png")
    write_text_atomic(out / "validation.md", markdown(rows, method, window_s))
    return rows


def _row(name, label, method, status, q, t, truth, estimate) -> dict:
    row = {"recording": name, "variant": label, "method": method, "status": status,
           "H0_bpm": q.H0_bpm if q else float("nan"),
           "DeltaV": q.DeltaV if q else float("nan"), "n_scored": int(truth.size)}
    row |= agreement(t, truth, estimate)
    s = score(t, truth, estimate)
    row |= {"smape": s["smape"], "nrmse": s["nrmse"], "message": ""}
    return row


def _pooled(label, method, items, const_by_rec) -> dict:
    """Pooled differences of one variant, and of the constant on the same recordings."""
    truth = np.concatenate([x for _, x, _ in items])
    est = np.concatenate([y for _, _, y in items])
    d = est - truth
    dc = np.concatenate([const_by_rec[n][1] - const_by_rec[n][0] for n, _, _ in items])
    return {"recording": f"pooled ({len(items)})", "variant": label,
            "method": "-" if label == CONSTANT else method,
            "status": "", "n_scored": int(d.size), "mad_mmHg": float(np.mean(np.abs(d))),
            "mean_diff_mmHg": float(np.mean(d)), "sd_diff_mmHg": float(np.std(d, ddof=1)),
            "constant_mad_same_recordings_mmHg": float(np.mean(np.abs(dc))),
            "message": "" if label == CONSTANT else
            f"constant on the same recordings: MAD {np.mean(np.abs(dc)):.1f}, "
            f"{np.mean(dc):+.1f} ± {np.std(dc, ddof=1):.1f} mmHg"}


def _write_csv(path, rows):
    fields = list(dict.fromkeys(k for r in rows for k in r))
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=fields, lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({k: f"{v:.4g}" if isinstance(v, float) else v for k, v in r.items()})


def bland_altman(pairs: dict, path) -> None:
    """One panel per variant: difference against mean of (P_hat, P), bias and 1.96 SD lines."""
    labels = list(pairs)
    fig, axes = subplots(1, len(labels), figsize=(4.2 * len(labels), 3.8), sharey=True,
                         squeeze=False)
    names = sorted({n for items in pairs.values() for n, _, _ in items})
    colours = {n: colormaps["tab20"](i % 20) for i, n in enumerate(names)}
    for ax, label in zip(axes[0], labels, strict=True):
        d_all = []
        for name, truth, est in pairs[label]:
            ax.scatter((truth + est) / 2, est - truth, s=2, alpha=0.4, color=colours[name],
                       label=name)
            d_all.append(est - truth)
        d = np.concatenate(d_all)
        bias, sd = np.mean(d), np.std(d, ddof=1)
        for y, ls in ((bias, "-"), (bias + 1.96 * sd, "--"), (bias - 1.96 * sd, "--")):
            ax.axhline(y, color="k", ls=ls, lw=1)
        ax.set_title(f"{label}\nbias {bias:+.1f}, SD {sd:.1f} mmHg", fontsize=9)
        ax.set_xlabel("mean of P_hat and measured MAP [mmHg]")
    axes[0][0].set_ylabel("P_hat - measured MAP [mmHg]")
    axes[0][-1].legend(fontsize=6, markerscale=4, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    save_figure(fig, path)


def _f(x, fmt=".1f"):
    return "" if x is None or (isinstance(x, float) and not np.isfinite(x)) else format(x, fmt)


def markdown(rows, method, window_s) -> str:
    lines = [f"# P_hat against measured MAP ({method}), scored after the first {window_s:g} s",
             "", f"Differences in mmHg (P_hat - measured). AAMI/ISO 81060-2 style criterion "
             f"|mean| <= {AAMI_MEAN_MMHG:g} and SD <= {AAMI_SD_MMHG:g} mmHg (a reading aid: "
             f"the standard is for cuff devices). r changes: correlation of the changes of "
             f"{CHANGE_BLOCK_S:g}-s means. The constant at the calibration mean is the "
             "baseline every method must beat.", "",
             "| recording | variant | MAD | mean diff ± SD | AAMI-style | r changes | SMAPE | "
             "NRMSE | calib. RMS | H0 bpm | DeltaV ml | note |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if "mad_mmHg" in r:
            meets = (abs(r["mean_diff_mmHg"]) <= AAMI_MEAN_MMHG
                     and r["sd_diff_mmHg"] <= AAMI_SD_MMHG)
            diff = f"{r['mean_diff_mmHg']:+.1f} ± {_f(r['sd_diff_mmHg'])}"
            aami = "yes" if meets else "no"
        else:
            diff = aami = ""
        lines.append(
            f"| {r['recording']} | {r['variant']} | {_f(r.get('mad_mmHg'))} | {diff} | {aami} "
            f"| {_f(r.get('r_changes'), '.2f')} | {_f(r.get('smape'), '.3f')} | "
            f"{_f(r.get('nrmse'), '.3f')} | {_f(r.get('calibration_rms_mmHg'))} | "
            f"{_f(r.get('H0_bpm'))} | {_f(r.get('DeltaV'))} | {r.get('message', '')} |")
    per_rec = [r for r in rows if not r["recording"].startswith("pooled") and "variant" in r]
    lines.append("")
    for variant in dict.fromkeys(r["variant"] for r in per_rec if r["variant"] != "-"):
        got = [r for r in per_rec if r["variant"] == variant]
        mad = [r["mad_mmHg"] for r in got if "mad_mmHg" in r]
        rc = [r["r_changes"] for r in got if np.isfinite(r.get("r_changes", np.nan))]
        n_fail = sum("mad_mmHg" not in r for r in got)
        if mad:
            lines.append(f"- {variant}: MAD {np.mean(mad):.1f} ± {np.std(mad):.1f} mmHg over "
                         f"{len(mad)} recordings ({n_fail} refused)"
                         + (f"; median r changes {np.median(rc):.2f}" if rc else ""))
    lines += ["", "Figures: `bland_altman.png` (all recordings, every variant) and one "
              "`<recording>.png` per recording."]
    return "\n".join(lines) + "\n"

