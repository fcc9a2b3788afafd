"""Figures of ``baroinv compare``: trajectories, error distributions, accuracy vs compute."""

from __future__ import annotations

from baroinv.baroreflex.data.events import events_of
from baroinv.baroreflex.run.estimate_files import read_estimate
from baroinv.baroreflex.run.plotting import legend_outside, method_color, new_figure, save_figure
from baroinv.comparisons.studies.figures import plot_reconstruction


def all_figures(out, recordings, methods, rows, max_panels: int = 4):
    figures = []
    for rec in recordings[:max_panels]:
        ests = []
        for m in methods:
            try:
                ests.append(read_estimate(out / "estimates" / m, rec.name))
            except OSError:
                continue
        path = plot_reconstruction(rec, ests, out / f"trajectories_{rec.name}.png",
                                   f"{rec.name}: every method", events=events_of(rec))
        figures.append(path)
    ok = [r for r in rows if not r["failed"]]
    for metric in ("nrmse", "smape"):
        keys = [f"{v}_{metric}" for v in ("H", "P", "Psp") if any(f"{v}_{metric}" in r
                                                                  for r in ok)]
        fig = new_figure(figsize=(4 * len(keys), 4), layout="constrained")
        axes = fig.subplots(1, len(keys), squeeze=False)
        for ax, k in zip(axes[0], keys, strict=True):
            data = [[r[k] for r in ok if r["method"] == m and k in r] for m in methods]
            keep = [i for i, d in enumerate(data) if d]
            box = ax.boxplot([data[i] for i in keep], tick_labels=[methods[i] for i in keep],
                             patch_artist=True)
            for patch, i in zip(box["boxes"], keep, strict=True):
                patch.set_facecolor(method_color(methods[i]))
                patch.set_alpha(0.6)
            ax.set_yscale("log")
            ax.set_title(k.replace("_", " "))
            ax.set_ylabel(f"{metric.upper()} [-]")
        figures.append(save_figure(fig, out / f"errors_{metric}.png"))
    fig = new_figure(figsize=(7.5, 4.5), layout="constrained")
    ax = fig.subplots()
    key = "Psp_nrmse" if any("Psp_nrmse" in r for r in ok) else "H_nrmse"
    for m in methods:
        pts = [(r["seconds"], r[key]) for r in ok if r["method"] == m and key in r]
        if pts:
            x, y = zip(*pts, strict=True)
            ax.scatter(x, y, label=m, s=18, color=method_color(m))
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("compute per recording [s]")
    ax.set_ylabel(key.replace("_", " "))
    legend_outside(ax)
    ax.set_title("accuracy against compute")
    figures.append(save_figure(fig, out / "accuracy_vs_compute.png"))
    return figures
