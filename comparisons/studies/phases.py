"""P_sp per protocol phase across subjects, with paired statistics (``baroinv phases``).

Phases come from each recording's events (``<name>.events.csv``): an event labelled
``"<phase> start"`` opens a phase and the next ``"<phase> end"`` closes it (the Stress-Predict
time log, ``baroinv.baroreflex.data.readers.stress_predict``, writes exactly these). Per subject
and phase:
the median P_sp [mmHg] (and P, H) over the phase's samples that carry no flag (inside A_stab,
no bound hit); a phase with fewer than ``MIN_SAMPLES`` such samples has no value. Where an
estimate carries a credible band (``Psp_lo``/``Psp_hi``) its phase medians are reported too.

Paired comparison, per task: task minus the subject's rest level (the mean of its rest phases'
medians; rest phases are those whose label starts with one of ``rest_prefixes``), over the
subjects that have both; Wilcoxon signed-rank test (two-sided, scipy), with Holm's correction
over the tasks. The same for H, so a P_sp change can be read beside the heart-rate change.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
from baroinv.baroreflex.data.atomic import atomic_path, write_text_atomic
from baroinv.baroreflex.estimators.result import Flag
from baroinv.baroreflex.run.plotting import save_figure, subplots

MIN_SAMPLES = 10
DEFAULT_REST = ("Relax",)


def phase_intervals(events) -> list[tuple[str, float, float]]:
    """[(phase, t_start, t_end)] from events labelled "<phase> start" / "<phase> end"."""
    open_at: dict[str, float] = {}
    out = []
    for t, label in sorted(events, key=lambda e: float(e[0])):
        label = str(label).strip()
        if label.endswith(" start"):
            open_at[label[:-6]] = float(t)
        elif label.endswith(" end") and label[:-4] in open_at:
            name = label[:-4]
            start = open_at.pop(name)
            if float(t) > start:
                out.append((name, start, float(t)))
    return out


def summarise(name: str, est, events) -> list[dict]:
    """One row per phase of one subject: medians over its unflagged samples."""
    rows = []
    clean = ~est.flagged(Flag.SAMPLE_PROBLEMS)
    for phase, t0, t1 in phase_intervals(events):
        inside = (est.t >= t0) & (est.t <= t1)
        use = inside & clean & np.isfinite(est.Psp)
        row = {"subject": name, "phase": phase, "t_start_s": t0, "t_end_s": t1,
               "samples": int(inside.sum()), "unflagged": int(use.sum())}
        ok = use.sum() >= MIN_SAMPLES
        for key, values in (("Psp", est.Psp), ("P", est.P), ("H", est.H),
                            ("Psp_lo", getattr(est, "Psp_lo", None)),
                            ("Psp_hi", getattr(est, "Psp_hi", None))):
            if values is not None:
                row[f"{key}_median"] = float(np.median(values[use])) if ok else float("nan")
        rows.append(row)
    return rows


def paired(rows: list[dict], tasks, rest_prefixes=DEFAULT_REST, key: str = "Psp_median"):
    """Task minus rest per subject, Wilcoxon signed-rank per task, Holm-adjusted p."""
    from scipy.stats import wilcoxon

    subjects = sorted({r["subject"] for r in rows})
    out = []
    for task in tasks:
        diffs, names = [], []
        for s in subjects:
            mine = [r for r in rows if r["subject"] == s]
            rest = [r[key] for r in mine if r["phase"].startswith(tuple(rest_prefixes))
                    and np.isfinite(r[key])]
            val = [r[key] for r in mine if r["phase"] == task and np.isfinite(r[key])]
            if rest and val:
                diffs.append(val[0] - float(np.mean(rest)))
                names.append(s)
        d = np.asarray(diffs)
        res = {"task": task, "quantity": key.replace("_median", ""), "subjects": int(d.size),
               "median_diff": float(np.median(d)) if d.size else float("nan"),
               "mean_diff": float(np.mean(d)) if d.size else float("nan"),
               "higher_in_task": int((d > 0).sum()), "W": float("nan"), "p": float("nan")}
        if d.size >= 6 and np.any(d != 0):
            w = wilcoxon(d)
            res["W"], res["p"] = float(w.statistic), float(w.pvalue)
        out.append(res)
    order = np.argsort([r["p"] if np.isfinite(r["p"]) else np.inf for r in out])
    running = 0.0
    m = sum(np.isfinite(r["p"]) for r in out)
    for rank, k in enumerate(order):
        p = out[k]["p"]
        if np.isfinite(p):
            running = max(running, min(1.0, (m - rank) * p))
            out[k]["p_holm"] = running
        else:
            out[k]["p_holm"] = float("nan")
    return out


def study(items, out, tasks=None, rest_prefixes=DEFAULT_REST, method: str = "") -> dict:
    """``items``: [(name, Estimate, events)]. Writes phases.csv, stats.csv, phases.md and
    phases.png into ``out``; returns {"rows", "stats", "failures"}."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rows, failures = [], []
    for name, est, events in items:
        if est is None or not est.ok:
            failures.append((name, "no estimate" if est is None else est.message))
            continue
        got = summarise(name, est, events)
        if not got:
            failures.append((name, "no phases in its events (need '<phase> start/end')"))
        rows += got
    if tasks is None:
        tasks = list(dict.fromkeys(r["phase"] for r in rows
                                   if not r["phase"].startswith(tuple(rest_prefixes))))
    stats = paired(rows, tasks, rest_prefixes) + paired(rows, tasks, rest_prefixes, "H_median")
    _write_csv(out / "phases.csv", rows)
    _write_csv(out / "stats.csv", stats)
    if rows:
        figure(rows, tasks, rest_prefixes, out / "phases.png")
    write_text_atomic(out / "phases.md", markdown(rows, stats, failures, tasks, rest_prefixes,
                                                  method))
    return {"rows": rows, "stats": stats, "failures": failures}


def _write_csv(path, rows):
    fields = list(dict.fromkeys(k for r in rows for k in r)) or ["empty"]
    with atomic_path(path) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=fields, lineterminator="\n")
        w.writeheader()
        for r in rows:
            w.writerow({k: f"{v:.5g}" if isinstance(v, float) else v for k, v in r.items()})


def protocol_order(rows) -> list[str]:
    """Phase names ordered by their median start time across subjects."""
    names = dict.fromkeys(r["phase"] for r in rows)
    return sorted(names, key=lambda p: np.median([r["t_start_s"] for r in rows
                                                  if r["phase"] == p]))


def figure(rows, tasks, rest_prefixes, path):
    """P_sp and H per phase: one line per subject (phases in protocol order), medians bold."""
    phases = protocol_order(rows)
    order = {p: i for i, p in enumerate(phases)}
    fig, axes = subplots(2, 1, figsize=(max(8, 0.9 * len(phases)), 7), sharex=True)
    for ax, key, unit in ((axes[0], "Psp_median", "P_sp [mmHg]"),
                          (axes[1], "H_median", "H [bpm]")):
        for s in sorted({r["subject"] for r in rows}):
            mine = sorted((order[r["phase"]], r[key]) for r in rows if r["subject"] == s)
            x, y = zip(*mine, strict=True)
            ax.plot(x, y, color="0.75", lw=0.7, marker=".", ms=3)
        med = [np.nanmedian([r[key] for r in rows if r["phase"] == p] or [np.nan])
               for p in phases]
        ax.plot(range(len(phases)), med, color="k", lw=2, marker="o", label="median")
        for i, p in enumerate(phases):
            if p in tasks:
                ax.axvspan(i - 0.4, i + 0.4, color="tab:red", alpha=0.08)
            elif p.startswith(tuple(rest_prefixes)):
                ax.axvspan(i - 0.4, i + 0.4, color="tab:blue", alpha=0.08)
        ax.set_ylabel(unit)
        ax.legend(loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8)
    axes[1].set_xticks(range(len(phases)), phases, rotation=30, ha="right", fontsize=8)
    axes[0].set_title("per-subject phase medians (grey), their median (black); tasks red, "
                      "rest blue", fontsize=9)
    save_figure(fig, path)


def _f(x, fmt=".2f"):
    return "" if not np.isfinite(x) else format(x, fmt)


def markdown(rows, stats, failures, tasks, rest_prefixes, method) -> str:
    subjects = sorted({r["subject"] for r in rows})
    phases = protocol_order(rows)
    lines = [f"# P_sp per protocol phase ({method}), {len(subjects)} subjects", "",
             f"Rest = phases starting with {', '.join(rest_prefixes)}; per subject the task "
             "value minus the mean of its rest phases; Wilcoxon signed-rank, two-sided, Holm "
             "over the tasks. Phase values are medians over unflagged samples.", "",
             "| phase | subjects with a value | median P_sp mmHg (IQR) | median H bpm (IQR) |",
             "|---|---|---|---|"]
    for p in phases:
        ps = np.array([r["Psp_median"] for r in rows if r["phase"] == p], float)
        hs = np.array([r["H_median"] for r in rows if r["phase"] == p], float)
        ps, hs = ps[np.isfinite(ps)], hs[np.isfinite(hs)]
        if ps.size:
            q = np.percentile(ps, [25, 50, 75])
            h = np.percentile(hs, [25, 50, 75])
            lines.append(f"| {p} | {ps.size} | {q[1]:.1f} ({q[0]:.1f}-{q[2]:.1f}) | "
                         f"{h[1]:.1f} ({h[0]:.1f}-{h[2]:.1f}) |")
        else:
            lines.append(f"| {p} | 0 | | |")
    lines += ["", "| task vs rest | quantity | subjects | median diff | mean diff | higher in "
              "task | W | p | p (Holm) |", "|---|---|---|---|---|---|---|---|---|"]
    for s in stats:
        lines.append(f"| {s['task']} | {s['quantity']} | {s['subjects']} | "
                     f"{_f(s['median_diff'])} | {_f(s['mean_diff'])} | {s['higher_in_task']} | "
                     f"{_f(s['W'], '.1f')} | {_f(s['p'], '.3g')} | {_f(s['p_holm'], '.3g')} |")
    if failures:
        lines += ["", f"Not included ({len(failures)}):"]
        lines += [f"- {n}: {m[:160]}" for n, m in failures]
    lines += ["", "Figure: `phases.png`."]
    return "\n".join(lines) + "\n"

