"""Figure conventions shared by every plot: one colour per method, labelled units, saving.

Library figures are built on :class:`matplotlib.figure.Figure` objects, never by switching
the backend: in a notebook :meth:`Estimate.plot
<baroinv.baroreflex.estimators.result.Estimate.plot>` shows
inline, and batch workers write files without any GUI. Formats: png, svg, pdf (from the
file's suffix).
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from baroinv.baroreflex.data.atomic import atomic_path

#: One colour per method, used by every figure of the project.
METHOD_COLORS = {
    "algebraic": "#1f77b4",
    "ocp": "#d62728",
    "piisne": "#2ca02c",
    "piisne_no_li": "#98df8a",
    "piisne_amortized": "#17becf",
    "smo": "#9467bd",
    "static": "#7f7f7f",
    "ukf": "#ff7f0e",
    "constant": "#bcbd22",
}
TRUTH_COLOR = "k"
FORMATS = ("png", "svg", "pdf")
#: Shared axis labels, with units.
LABELS = {"t": "t [s]", "H": "H [bpm]", "P": "P [mmHg]", "Psp": "P_sp [mmHg]",
          "s": "s = T_p [-]", "Y": "Y [s^-2]", "D": "D [-]"}


def method_color(name: str) -> str:
    """The method's colour; unknown methods get a stable colour from the tab20 cycle."""
    if name in METHOD_COLORS:
        return METHOD_COLORS[name]
    from matplotlib import colormaps

    return colormaps["tab20"](sum(map(ord, name)) % 20)


def new_figure(*, interactive: bool = False, **kwargs):
    """A figure: through pyplot when ``interactive`` (shown inline in notebooks), otherwise a
    bare Figure that no backend or global state knows about (for files)."""
    if interactive:
        import matplotlib.pyplot as plt

        return plt.figure(**kwargs)
    from matplotlib.figure import Figure

    return Figure(**kwargs)


_default_format: str | None = None


def set_default_format(fmt: str | None) -> None:
    """Format of every figure saved without an explicit one (``--format``); None: the
    file's suffix."""
    global _default_format
    if fmt is not None and fmt not in FORMATS:
        raise ValueError(f"figure format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    _default_format = fmt


def subplots(*grid, figsize, interactive: bool = False, **kwargs):
    """``(figure, axes)`` like ``pyplot.subplots`` with constrained layout, on a figure from
    :func:`new_figure` (no global state unless ``interactive``)."""
    fig = new_figure(interactive=interactive, figsize=figsize, layout="constrained")
    return fig, fig.subplots(*grid, **kwargs)


def figure_path(path: str | os.PathLike, fmt: str | None = None) -> Path:
    """``path`` with the suffix of ``fmt`` (else the default format, else the suffix, else
    png)."""
    path = Path(path)
    fmt = fmt or _default_format or path.suffix.lstrip(".") or "png"
    if fmt not in FORMATS:
        raise ValueError(f"figure format must be one of {', '.join(FORMATS)}, got {fmt!r}")
    return path.with_suffix(f".{fmt}")


def save_figure(fig, path: str | os.PathLike, fmt: str | None = None, dpi: int = 110) -> Path:
    """Write ``fig`` atomically; returns the path written (its suffix follows ``fmt``)."""
    path = figure_path(path, fmt)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=dpi, format=path.suffix.lstrip("."))
    return path


def legend_outside(ax, **kwargs):
    """A legend beside the axes, never over the data."""
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0,
                  fontsize=7, frameon=False, **kwargs)


def shade_mask(ax, t, mask, color="0.85", label=None):
    """Grey spans over the runs where ``mask`` holds."""
    mask = np.asarray(mask, bool)
    if not mask.any():
        return
    edges = np.flatnonzero(np.diff(np.concatenate([[0], mask.astype(int), [0]])))
    for i, (a, b) in enumerate(zip(edges[::2], edges[1::2], strict=True)):
        ax.axvspan(t[a], t[min(b, t.size - 1)], color=color, lw=0, zorder=0,
                   label=label if i == 0 else None)


def plot_estimates(estimates, recording=None, *, axes=None, title: str | None = None,
                   interactive: bool = False, events=None):
    """Measured H with each estimate's H, P, P_sp (and truth where known), and s.

    Grey spans mark samples outside A_stab in the first estimate, light orange ones where it
    sits on a bound (P at P_min, s at its margin) for long; ``events`` is a sequence of
    (t [s], label) drawn as vertical lines. ``axes``: four axes to draw into (else a new
    figure). Returns the figure.
    """
    estimates = list(estimates)
    if axes is None:
        fig = new_figure(interactive=interactive, figsize=(12, 9), layout="constrained")
        axes = fig.subplots(4, 1, sharex=True)
    else:
        axes = np.ravel(axes)
        if len(axes) != 4:
            raise ValueError("plot_estimates needs four axes (H, P, P_sp, s)")
        fig = axes[0].figure
    ax_h, ax_p, ax_u, ax_s = axes
    if recording is not None:
        ax_h.plot(recording.t, recording.H, color="0.6", lw=0.6, label="measured H")
        for name, ax in (("P", ax_p), ("Psp", ax_u)):
            truth = getattr(recording, name)
            if truth is not None:
                ax.plot(recording.t, truth, color=TRUTH_COLOR, lw=1.2,
                        label=f"{name} (truth / reference)")
    for est in estimates:
        c = method_color(est.method)
        ax_h.plot(est.t, est.H, color=c, lw=1.0, label=f"{est.method}")
        ax_p.plot(est.t, est.P, color=c, lw=1.0, ls="--", label=f"{est.method}")
        ax_u.plot(est.t, est.Psp, color=c, lw=1.0, ls="--", label=f"{est.method}")
        ax_s.plot(est.t, est.s, color=c, lw=1.0, label=f"{est.method}")
        for lo, hi, ax in (("P_lo", "P_hi", ax_p), ("Psp_lo", "Psp_hi", ax_u)):
            band = getattr(est, "bands", {}) or {}
            if lo in band and hi in band:
                ax.fill_between(est.t, band[lo], band[hi], color=c, alpha=0.2, lw=0)
    if estimates:
        from baroinv.baroreflex.estimators.result import Flag

        first = estimates[0]
        for ax in axes:
            shade_mask(ax, first.t, first.flagged(Flag.OUTSIDE_A_STAB),
                       label="outside A_stab" if ax is ax_h else None)
            shade_mask(ax, first.t, first.flagged(Flag.ON_BOUND), color="#fde0c5",
                       label="on a bound (P_min or s margin)" if ax is ax_h else None)
    for t_event, label in events or ():
        for ax in axes:
            ax.axvline(t_event, color="0.3", lw=0.8, ls=":")
        ax_h.annotate(str(label), (t_event, 1.0), xycoords=("data", "axes fraction"),
                      fontsize=7, rotation=90, va="top", ha="right")
    for ax, key in ((ax_h, "H"), (ax_p, "P"), (ax_u, "Psp"), (ax_s, "s")):
        ax.set_ylabel(LABELS[key])
        ax.grid(alpha=0.3)
        legend_outside(ax)
    ax_s.set_ylim(-0.02, 1.02)
    ax_s.set_xlabel(LABELS["t"])
    if title or recording is not None:
        fig.suptitle(title or recording.name)
    return fig
