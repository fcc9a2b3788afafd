"""Figures: one recording from measured heart rate to reconstructed P and P_sp."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from baroreflex.atomic import atomic_path  # noqa: E402
from baroreflex.estimate import FLAG_OUTSIDE_A_STAB  # noqa: E402

COLORS = {"algebraic": "tab:blue", "ocp": "tab:red", "piisne": "tab:green", "smo": "tab:purple"}


def _shade_flags(ax, t, flags):
    bad = (flags & FLAG_OUTSIDE_A_STAB) > 0
    if not bad.any():
        return
    edges = np.flatnonzero(np.diff(np.concatenate([[0], bad.astype(int), [0]])))
    for a, b in zip(edges[::2], edges[1::2], strict=True):
        ax.axvspan(t[a], t[min(b, t.size - 1)], color="0.85", lw=0, zorder=0)


def plot_reconstruction(recording, estimates, path, title: str | None = None) -> None:
    """Measured H with each estimate's H, P, P_sp (and truth where known), and s.

    Grey bands mark samples outside A_stab in the first estimate.
    """
    fig, axes = plt.subplots(4, 1, figsize=(11, 9), sharex=True, constrained_layout=True)
    ax_h, ax_p, ax_u, ax_s = axes
    ax_h.plot(recording.t, recording.H, color="0.6", lw=0.6, label="measured H")
    for name, truth, ax in (("P", recording.P, ax_p), ("Psp", recording.Psp, ax_u)):
        if truth is not None:
            ax.plot(recording.t, truth, color="k", lw=1.2, label=f"{name} (truth / reference)")
    for est in estimates:
        c = COLORS.get(est.method, None)
        ax_h.plot(est.t, est.H, color=c, lw=1.0, label=f"{est.method} H")
        ax_p.plot(est.t, est.P, color=c, lw=1.0, ls="--", label=f"{est.method} P")
        ax_u.plot(est.t, est.Psp, color=c, lw=1.0, ls="--", label=f"{est.method} Psp")
        ax_s.plot(est.t, est.s, color=c, lw=1.0, label=f"{est.method} s")
    if estimates:
        for ax in axes:
            _shade_flags(ax, estimates[0].t, estimates[0].flags)
    ax_h.set_ylabel("H [bpm]")
    ax_p.set_ylabel("P [mmHg]")
    ax_u.set_ylabel("P_sp [mmHg]")
    ax_s.set_ylabel("s = T_p")
    ax_s.set_ylim(-0.02, 1.02)
    ax_s.set_xlabel("t [s]")
    for ax in axes:
        ax.legend(loc="upper right", fontsize=7, ncol=3)
        ax.grid(alpha=0.3)
    fig.suptitle(title or recording.name)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
