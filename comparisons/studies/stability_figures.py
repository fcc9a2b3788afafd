"""Figures of the stability study (paper Fig. 4); each writes its file and returns the figure."""

from __future__ import annotations

import numpy as np
from baroinv.baroreflex.run.plotting import new_figure, save_figure


def surface(path, es, ed, C):
    """3-D surface of log10 C_H over (log10 eps_sat, log10 eps_deg); empty A_stab left out."""
    X, Yg = np.meshgrid(np.log10(es), np.log10(ed), indexing="ij")
    Z = np.log10(C)
    fig = new_figure(figsize=(8, 6))
    ax = fig.add_subplot(projection="3d")
    ax.plot_surface(X, Yg, np.ma.masked_invalid(Z), cmap="viridis", linewidth=0)
    ax.set_xlabel("saturation margin, log10 eps_sat")
    ax.set_ylabel("degeneracy margin, log10 eps_deg")
    ax.set_zlabel("log10 C_H")
    ax.set_title("Stability constant C_H over the A_stab margins (blank: A_stab empty)")
    save_figure(fig, path)
    return fig


def envelopes(path, mc):
    q = mc["percentiles"]
    fig = new_figure(figsize=(12, 4.5), layout="constrained")
    axes = fig.subplots(1, 2)
    panels = (
        (axes[0], "along_eps_sat", mc["eps_sat"], "saturation margin eps_sat (log scale)",
         f"eps_deg = {mc['eps_deg_fixed']:.3g}"),
        (axes[1], "along_eps_deg", mc["eps_deg"], "degeneracy margin eps_deg (log scale)",
         f"eps_sat = {mc['eps_sat_fixed']:.3g}"),
    )
    for ax, key, x, label, fixed in panels:
        P = np.log10(mc[key])
        ax.fill_between(x, P[:, 0], P[:, -1], alpha=0.2, color="tab:blue",
                        label=f"{q[0]}-{q[-1]} %")
        ax.fill_between(x, P[:, 1], P[:, -2], alpha=0.4, color="tab:blue",
                        label=f"{q[1]}-{q[-2]} %")
        ax.plot(x, P[:, 2], color="tab:blue", label="median")
        ax.set_xscale("log")
        ax.set_xlabel(label)
        ax.set_ylabel("stability constant, log10 C_H")
        ax.set_title(f"{fixed}; sampled: {', '.join(mc['sampled'])}")
        ax.legend()
        ax.grid(alpha=0.3)
    save_figure(fig, path)
    return fig


def empirical(path, rows):
    bound = np.array([r["bound"] for r in rows])
    actual = np.array([r["actual"] for r in rows])
    fig = new_figure(figsize=(12, 4.5), layout="constrained")
    axes = fig.subplots(1, 2)
    axes[0].loglog(actual, bound, ".", ms=3)
    lim = [min(actual.min(), bound.min()), max(actual.max(), bound.max())]
    axes[0].plot(lim, lim, "k--", lw=1, label="bound = actual")
    axes[0].set_xlabel("measured amplification ||du|| / ||dH||_W2")
    axes[0].set_ylabel("bound: C_H at the pair's margins")
    axes[0].legend()
    axes[1].hist(np.log10(bound / actual), bins=40)
    axes[1].set_xlabel("how far the bound lies above, log10(bound / actual)")
    axes[1].set_ylabel("number of pairs")
    axes[1].set_title("how conservative the bound is")
    save_figure(fig, path)
    return fig
