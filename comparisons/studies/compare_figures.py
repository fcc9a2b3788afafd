"""Figures of ``baroinv compare``: trajectories, error distributions, accuracy vs compute."""

from __future__ import annotations

from baroinv.baroreflex.data.events import events_of
from baroinv.baroreflex.run.estimate_files import read_estimate
from baroinv.baroreflex.run.plotting import legend_outside, method_color, new_figure, save_figure
from baroinv.comparisons.studies.figures import plot_reconstruction

#: What each error panel scores, in words.
_VARIABLES = {"H": "heart rate H", "P": "arterial pressure P", "Psp": "set-point P_sp"}


def _readable_log_ticks(axis, max_ratio: float = 30.0):
    """Within a span of less than ``max_ratio`` a log axis labels its minor ticks in
    scientific notation and they run into each other: plain labels at 1, 2, 5 x 10^k (a
    few evenly spaced ones where fewer than three of those fall inside), minor ticks
    unlabelled."""
    import numpy as np
    from matplotlib.ticker import FixedLocator, FuncFormatter, MaxNLocator, NullFormatter

    lo, hi = sorted(axis.get_view_interval())
    if not (lo > 0 and hi / lo < max_ratio):
        return
    k = np.arange(np.floor(np.log10(lo)), np.ceil(np.log10(hi)) + 1)
    ticks = [m * 10.0 ** e for e in k for m in (1, 2, 5) if lo <= m * 10.0 ** e <= hi]
    axis.set_major_locator(FixedLocator(ticks) if len(ticks) >= 3
                           else MaxNLocator(nbins=4, steps=[1, 2, 2.5, 5, 10]))
    axis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:.2g}"))
    axis.set_minor_formatter(NullFormatter())


def error_figure(rows, methods, metric: str):
    """Box plots of ``metric`` ("nrmse" or "smape") per method, one panel per variable.

    Horizontal: one row per method, named on the left where every name reads however many
    methods there are (method names on a shared x axis ran into each other). Methods keep
    their row in every panel, the first at the top. Returns the figure (None when no row
    has the metric).
    """
    keys = [v for v in ("H", "P", "Psp") if any(f"{v}_{metric}" in r for r in rows)]
    if not keys:
        return None
    n = len(methods)
    fig = new_figure(figsize=(3.6 * len(keys) + 1.2, 1.2 + 0.36 * n), layout="constrained")
    axes = fig.subplots(1, len(keys), squeeze=False, sharey=True)[0]
    rows_of = {m: n - 1 - i for i, m in enumerate(methods)}
    for ax, v in zip(axes, keys, strict=True):
        k = f"{v}_{metric}"
        data = {m: [r[k] for r in rows if r["method"] == m and k in r] for m in methods}
        keep = [m for m in methods if data[m]]
        if keep:
            box = ax.boxplot([data[m] for m in keep], positions=[rows_of[m] for m in keep],
                             orientation="horizontal", patch_artist=True, widths=0.6,
                             medianprops={"color": "k", "lw": 1.2})
            for patch, m in zip(box["boxes"], keep, strict=True):
                patch.set_facecolor(method_color(m))
                patch.set_alpha(0.7)
        ax.set_xscale("log")
        _readable_log_ticks(ax.xaxis)
        ax.set_title(f"{_VARIABLES[v]}", fontsize=10)
        ax.set_xlabel(f"{metric.upper()} (dimensionless, log scale)")
        ax.grid(axis="x", alpha=0.3)
    axes[0].set_yticks(range(n), [methods[n - 1 - i] for i in range(n)])
    axes[0].set_ylim(-0.6, n - 0.4)
    fig.suptitle(f"{metric.upper()} per recording, by method (lower is better)", fontsize=11)
    return fig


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
        fig = error_figure(ok, methods, metric)
        if fig is not None:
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
    ax.set_xlabel("compute time per recording [s]")
    var = key.split("_")[0]
    ax.set_ylabel(f"NRMSE of {_VARIABLES[var]} (dimensionless)")
    legend_outside(ax)
    ax.set_title("accuracy against compute (lower left is better)")
    figures.append(save_figure(fig, out / "accuracy_vs_compute.png"))
    return figures
