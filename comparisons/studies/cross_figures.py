"""Figures of the cross-subject study (paper Fig. 5-6); each writes its file, returns the figure."""

from __future__ import annotations

import numpy as np
from baroinv.baroreflex.run.plotting import (
    MEASURED_STYLE,
    TRUTH_COLOR,
    legend_outside,
    method_color,
    new_figure,
    save_figure,
)
from scipy.stats import gaussian_kde


def heatmap(path, M, rows, cols, title):
    fig = new_figure(figsize=(1.0 + 0.55 * len(cols), 1.0 + 0.45 * len(rows)),
                     layout="constrained")
    ax = fig.subplots()
    im = ax.imshow(M, cmap="viridis", aspect="auto")
    ax.set_xticks(range(len(cols)), cols, rotation=90, fontsize=7)
    ax.set_yticks(range(len(rows)), rows, fontsize=7)
    ax.set_xlabel("source (model trained on)")
    ax.set_ylabel("target (evaluated on)")
    fig.colorbar(im, ax=ax)
    ax.set_title(title, fontsize=9)
    save_figure(fig, path)
    return fig


def violins(path, M, rows, cols, var):
    data = [M[[i for i, r in enumerate(rows) if r != c], j] for j, c in enumerate(cols)]
    data = [d[np.isfinite(d)] for d in data]
    fig = new_figure(figsize=(1.5 + 0.6 * len(cols), 4), layout="constrained")
    ax = fig.subplots()
    keep = [k for k, d in enumerate(data) if d.size > 1]
    if keep:
        ax.violinplot([data[k] for k in keep], positions=keep, showmedians=True)
    ax.set_xticks(range(len(cols)), cols, rotation=90, fontsize=7)
    ax.set_ylabel(f"NRMSE of {var} on the other recordings")
    ax.set_title(f"Cross-subject NRMSE of {var} per source model")
    save_figure(fig, path)
    return fig


def offdiag(path, target, est, pair, label, band_energies):
    fig = new_figure(figsize=(12, 7), layout="constrained")
    gs = fig.add_gridspec(2, 3)
    ax_h = fig.add_subplot(gs[0, :2])
    ax_p = fig.add_subplot(gs[1, :2], sharex=ax_h)
    ax_lf = fig.add_subplot(gs[0, 2])
    ax_hf = fig.add_subplot(gs[1, 2])
    c = method_color("piisne")
    ax_h.plot(target.t, target.H, label="measured H", zorder=1.8, **MEASURED_STYLE)
    ax_h.plot(est.t, est.H, color=c, lw=1.2, label="PIISNE H")
    ax_h.set_ylabel("heart rate H [bpm]")
    legend_outside(ax_h)
    # P solid, P_sp dashed; the estimate in PIISNE's colour, the truth in black
    ax_p.plot(est.t, est.P, color=c, lw=1.2, label="PIISNE P")
    ax_p.plot(est.t, est.Psp, color=c, lw=1.2, ls="--", label="PIISNE P_sp")
    # only simulated recordings carry P_sp, and there P is the truth; else P is measured
    kind = "true" if target.Psp is not None else "measured"
    for name, truth, ls in (("P", target.P, "-"), ("P_sp", target.Psp, "--")):
        if truth is not None:
            ax_p.plot(target.t, truth, color=TRUTH_COLOR, lw=0.9, ls=ls, label=f"{kind} {name}")
    ax_p.set_ylabel("pressure P, set-point P_sp [mmHg]")
    ax_p.set_xlabel("t [s]")
    legend_outside(ax_p)
    lf_m, hf_m = band_energies(target.t, target.H)
    lf_e, hf_e = band_energies(est.t, est.H)
    for ax, a, b, band in ((ax_lf, lf_m, lf_e, "LF 0.04-0.15 Hz"), (ax_hf, hf_m, hf_e,
                                                                    "HF 0.15-0.4 Hz")):
        for x, lab, colour in ((a, "measured", MEASURED_STYLE["color"]), (b, "PIISNE", c)):
            x = np.log10(x[x > 0])
            if x.size > 2 and np.ptp(x) > 0:
                g = np.linspace(x.min() - 0.5, x.max() + 0.5, 200)
                ax.plot(g, gaussian_kde(x)(g), color=colour, label=lab)
        ax.set_xlabel(f"log10 band energy, {band} [bpm^2]")
        ax.set_ylabel("density over 60-s windows")
        ax.legend(fontsize=7)
    fig.suptitle(f"{label} off-diagonal case: model {pair[0]} on recording {pair[1]}")
    save_figure(fig, path)
    return fig
