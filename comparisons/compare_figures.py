"""Figures of ``baroinv compare``: trajectories, error distributions, accuracy vs compute."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402

from baroreflex.atomic import atomic_path  # noqa: E402
from baroreflex.estimate import read_estimate  # noqa: E402
from comparisons.figures import plot_reconstruction  # noqa: E402


def _save(fig, path):
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=100, format="png")
    plt.close(fig)


def all_figures(out, recordings, methods, rows, max_panels: int = 4):
    figures = []
    for rec in recordings[:max_panels]:
        ests = []
        for m in methods:
            try:
                ests.append(read_estimate(out / "estimates" / m, rec.name))
            except OSError:
                continue
        path = out / f"trajectories_{rec.name}.png"
        plot_reconstruction(rec, ests, path, f"{rec.name}: every method")
        figures.append(path)
    ok = [r for r in rows if not r["failed"]]
    for metric in ("nrmse", "smape"):
        keys = [f"{v}_{metric}" for v in ("H", "P", "Psp") if any(f"{v}_{metric}" in r
                                                                  for r in ok)]
        fig, axes = plt.subplots(1, len(keys), figsize=(4 * len(keys), 4),
                                 constrained_layout=True, squeeze=False)
        for ax, k in zip(axes[0], keys, strict=True):
            data = [[r[k] for r in ok if r["method"] == m and k in r] for m in methods]
            keep = [i for i, d in enumerate(data) if d]
            ax.boxplot([data[i] for i in keep], tick_labels=[methods[i] for i in keep])
            ax.set_yscale("log")
            ax.set_title(k.replace("_", " "))
        path = out / f"errors_{metric}.png"
        _save(fig, path)
        figures.append(path)
    fig, ax = plt.subplots(figsize=(6, 4.5), constrained_layout=True)
    key = "Psp_nrmse" if any("Psp_nrmse" in r for r in ok) else "H_nrmse"
    for m in methods:
        pts = [(r["seconds"], r[key]) for r in ok if r["method"] == m and key in r]
        if pts:
            x, y = zip(*pts, strict=True)
            ax.scatter(x, y, label=m, s=18)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("compute per recording [s]")
    ax.set_ylabel(key.replace("_", " "))
    ax.legend()
    ax.set_title("accuracy against compute")
    path = out / "accuracy_vs_compute.png"
    _save(fig, path)
    figures.append(path)
    return figures
