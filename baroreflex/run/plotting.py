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

#: One colour per method, used by every figure of the project. No method is grey or black:
#: those belong to the data (:data:`MEASURED_STYLE`) and the truth (:data:`TRUTH_COLOR`).
METHOD_COLORS = {
    "algebraic": "#1f77b4",
    "ocp": "#d62728",
    "piisne": "#2ca02c",
    "piisne_no_li": "#98df8a",
    "piisne_amortized": "#17becf",
    "piisne_per_recording": "#393b79",
    "smo": "#9467bd",
    "static": "#8c564b",
    "ukf": "#ff7f0e",
    "wiener": "#e377c2",
    "constant": "#bcbd22",
}
TRUTH_COLOR = "k"
#: How measured data (the recording's H) are drawn: small grey dots, one per sample, so they
#: never read as one more method's line.
MEASURED_STYLE = {"color": "0.45", "ls": "none", "marker": ".", "ms": 2.5, "alpha": 0.8}
FORMATS = ("png", "svg", "pdf")
#: Shared axis labels: words, the symbol, the unit.
LABELS = {"t": "t [s]", "H": "H [bpm]", "P": "P [mmHg]", "Psp": "P_sp [mmHg]",
          "s": "s = T_p (dimensionless)", "Y": "Y = dH/dt - delta_H (H0 - H) [s^-2]",
          "D": "D = dQ/ds (dimensionless)"}
#: What each panel of :func:`plot_estimates` shows, in words (its title).
PANEL_TITLES = {"H": "heart rate: measured and as each estimate explains it",
                "P": "mean arterial pressure", "Psp": "baroreflex set-point",
                "s": "parasympathetic activity s = T_p, the baroreflex output (0 to 1)"}
_GREYS = {"#7f7f7f", "#c7c7c7"}


def method_color(name: str) -> str:
    """The method's colour; unknown methods get a stable colour from the tab20 cycle, never
    a grey and never one that a known method has."""
    if name in METHOD_COLORS:
        return METHOD_COLORS[name]
    from matplotlib import colormaps
    from matplotlib.colors import to_hex

    taken = set(METHOD_COLORS.values()) | _GREYS
    free = [c for c in (to_hex(colormaps["tab20"](i)) for i in range(20)) if c not in taken]
    return free[sum(map(ord, name)) % len(free)]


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


def _roughness(est) -> float:
    """Spread [mmHg] of P_sp about its own 2-s moving average: how noisy the trace looks."""
    t, x = np.asarray(est.t, float), np.asarray(est.Psp, float)
    if t.size < 8 or not np.all(np.isfinite(x)):
        return 0.0
    dt = float(np.median(np.diff(t)))
    k = int(max(3, min(t.size // 2, round(2.0 / dt if dt > 0 else 3)))) | 1
    mean = np.convolve(x, np.ones(k) / k, mode="same")
    return float(np.std((x - mean)[k:-k])) if t.size > 2 * k else 0.0


def noisy_methods(estimates, factor: float = 5.0, floor_mmHg: float = 0.2) -> set[int]:
    """Indices of the estimates whose P_sp is much noisier than the others' (more than
    ``factor`` times the median roughness of the rest, and above ``floor_mmHg``); figures
    draw them thin and underneath so they do not hide the rest."""
    rough = [_roughness(e) for e in estimates]
    out = set()
    for i, r in enumerate(rough):
        rest = rough[:i] + rough[i + 1:]
        if rest and r > floor_mmHg and r > factor * float(np.median(rest)):
            out.add(i)
    return out


def _finite(x) -> np.ndarray:
    x = np.asarray(x, float).ravel()
    return x[np.isfinite(x)]


def robust_limits(curves, bands=(), *, q: float = 0.01, reach: float = 0.75,
                  min_span: float = 2.0):
    """y-limits (lo, hi) for a panel of ``curves`` (estimates, truth) and ``bands`` ((lo, hi)
    pairs), or None when nothing is finite.

    The bulk is the ``q`` to 1 - ``q`` quantile range of the curves (of the bands when there
    are no curves). Whatever lies beyond it, curve or band, is taken in only up to ``reach``
    times the bulk's span: a band that explodes for a few seconds (at an edge, or where the
    inverse is ill-posed) no longer flattens the estimates into a line.
    """
    curves = [c for c in map(_finite, curves) if c.size]
    edges = [c for lo_hi in bands for c in map(_finite, lo_hi) if c.size]
    if not curves and not edges:
        return None
    bulk = np.concatenate(curves or edges)
    a, b = (float(x) for x in np.quantile(bulk, [q, 1.0 - q]))
    span = max(b - a, min_span)
    every = np.concatenate(curves + edges)
    lo = max(float(every.min()), a - reach * span)
    hi = min(float(every.max()), b + reach * span)
    if hi - lo < min_span:
        mid = 0.5 * (hi + lo)
        lo, hi = mid - 0.5 * min_span, mid + 0.5 * min_span
    pad = 0.04 * (hi - lo)
    return lo - pad, hi + pad


def _band_label(est) -> str:
    band = (getattr(est, "extra", None) or {}).get("band")
    level = band.get("level") if isinstance(band, dict) else None
    if isinstance(level, int | float) and 0 < level < 1:
        return f"{est.method} {100 * level:.0f} % band"
    return f"{est.method} band"


def _clip_note(ax, lims, parts, unit="mmHg"):
    """Clip what ``parts`` (label, t, lo, hi) draw outside ``lims`` and say so on the axes;
    returns the note's text (None when nothing reached outside)."""
    lo, hi = lims
    notes = []
    for label, t, a, b in parts:
        a, b = np.asarray(a, float), np.asarray(b, float)
        out = np.isfinite(a) & np.isfinite(b) & ((a < lo) | (b > hi))
        if out.any():
            t = np.asarray(t, float)
            edges = np.flatnonzero(np.diff(np.concatenate([[0], out.astype(int), [0]])))
            runs = list(zip(edges[::2], edges[1::2] - 1, strict=True))
            when = ("at " + ", ".join(f"{t[i]:.0f}-{t[j]:.0f} s" if t[j] - t[i] >= 0.5
                                      else f"{t[i]:.0f} s" for i, j in runs)
                    if len(runs) <= 3 else f"in {100 * out.mean():.0f} % of the samples")
            notes.append(f"{label} reaches {np.nanmin(a):.0f} to {np.nanmax(b):.0f} {unit}, "
                         f"beyond the axis {when}")
    if not notes:
        return None
    text = "axis clipped to the data: " + "; ".join(notes)
    ax.text(0.005, 0.98, text, transform=ax.transAxes, fontsize=7, va="top", ha="left",
            color="0.2", bbox={"facecolor": "white", "alpha": 0.75, "lw": 0, "pad": 1.5},
            zorder=5)
    return text


def plot_estimates(estimates, recording=None, *, axes=None, title: str | None = None,
                   interactive: bool = False, events=None):
    """Measured H with each estimate's H, P, P_sp (and truth where known), and s.

    Every method has its own colour (:func:`method_color`); measured H is drawn as grey
    dots and the truth in black. Credible bands are shaded and named in the legend. The P
    and P_sp axes follow the data (:func:`robust_limits`): a band or trace that runs far
    outside is clipped to the axis and a note on the panel gives its range and times. An
    estimate much noisier than the others (:func:`noisy_methods`, typically the SMO) is
    drawn thin and underneath. Grey spans mark samples outside A_stab in the first
    estimate, light orange ones where it sits on a bound (P at P_min, s at its margin) for
    long; ``events`` is a sequence of (t [s], label) drawn as vertical lines. ``axes``: four
    axes to draw into (else a new figure). Returns the figure.
    """
    estimates = list(estimates)
    if axes is None:
        fig = new_figure(interactive=interactive, figsize=(12, 9.5), layout="constrained")
        axes = fig.subplots(4, 1, sharex=True)
    else:
        axes = np.ravel(axes)
        if len(axes) != 4:
            raise ValueError("plot_estimates needs four axes (H, P, P_sp, s)")
        fig = axes[0].figure
    ax_h, ax_p, ax_u, ax_s = axes
    curves = {"P": [], "Psp": []}
    bands = {"P": [], "Psp": []}
    parts = {"P": [], "Psp": []}
    if recording is not None:
        ax_h.plot(recording.t, recording.H, label="measured H", zorder=1.8, **MEASURED_STYLE)
        for name, ax in (("P", ax_p), ("Psp", ax_u)):
            truth = getattr(recording, name)
            if truth is not None:
                # only simulated recordings carry P_sp (Recording), and their P is the truth
                simulated = recording.Psp is not None
                ax.plot(recording.t, truth, color=TRUTH_COLOR, lw=1.4, zorder=3,
                        label="true P_sp" if name == "Psp" else
                        "true P" if simulated else "measured P (reference)")
                curves[name].append(truth)
                parts[name].append(("truth", recording.t, truth, truth))
    noisy = noisy_methods(estimates) if len(estimates) > 1 else set()
    for i, est in enumerate(estimates):
        c = method_color(est.method)
        thin = i in noisy
        style = ({"lw": 0.6, "alpha": 0.6, "zorder": 1.6} if thin
                 else {"lw": 1.3, "zorder": 2.2})
        label = f"{est.method} (noisy, drawn thin)" if thin else est.method
        ax_h.plot(est.t, est.H, color=c, label=label, **style)
        ax_p.plot(est.t, est.P, color=c, label=label, **style)
        ax_u.plot(est.t, est.Psp, color=c, label=label, **style)
        ax_s.plot(est.t, est.s, color=c, label=label, **style)
        curves["P"].append(est.P)
        curves["Psp"].append(est.Psp)
        parts["P"].append((est.method, est.t, est.P, est.P))
        parts["Psp"].append((est.method, est.t, est.Psp, est.Psp))
        band = getattr(est, "bands", {}) or {}
        for lo, hi, name in (("P_lo", "P_hi", "P"), ("Psp_lo", "Psp_hi", "Psp")):
            if lo in band and hi in band:
                bands[name].append((band[lo], band[hi]))
                parts[name].append((f"{est.method} band", est.t, band[lo], band[hi]))
    for name, ax in (("P", ax_p), ("Psp", ax_u)):
        lims = robust_limits(curves[name], bands[name])
        if lims is not None:
            ax.set_ylim(*lims)
            _clip_note(ax, lims, parts[name])
    for est in estimates:
        band = getattr(est, "bands", {}) or {}
        for lo, hi, ax in (("P_lo", "P_hi", ax_p), ("Psp_lo", "Psp_hi", ax_u)):
            if lo in band and hi in band:
                y0, y1 = ax.get_ylim()
                ax.fill_between(est.t, np.clip(band[lo], y0, y1), np.clip(band[hi], y0, y1),
                                color=method_color(est.method), alpha=0.2, lw=0, zorder=1,
                                label=_band_label(est))
                ax.set_ylim(y0, y1)
    if estimates:
        from baroinv.baroreflex.estimators.result import Flag

        first = estimates[0]
        for ax in axes:
            shade_mask(ax, first.t, first.flagged(Flag.OUTSIDE_A_STAB),
                       label="outside A_stab (inverse ill-posed)" if ax is ax_h else None)
            shade_mask(ax, first.t, first.flagged(Flag.ON_BOUND), color="#fde0c5",
                       label="on a bound (P_min or s margin)" if ax is ax_h else None)
    for t_event, label in events or ():
        for ax in axes:
            ax.axvline(t_event, color="0.3", lw=0.8, ls=":")
        ax_h.annotate(str(label), (t_event, 1.0), xycoords=("data", "axes fraction"),
                      fontsize=7, rotation=90, va="top", ha="right")
    for ax, key in ((ax_h, "H"), (ax_p, "P"), (ax_u, "Psp"), (ax_s, "s")):
        ax.set_ylabel(LABELS[key])
        ax.set_title(PANEL_TITLES[key], loc="left", fontsize=9)
        ax.grid(alpha=0.3)
        legend_outside(ax, markerscale=3)
    ax_s.set_ylim(-0.02, 1.02)
    ax_s.set_xlabel(LABELS["t"])
    if title or recording is not None:
        fig.suptitle(title or recording.name)
    return fig
