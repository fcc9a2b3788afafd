"""Figures: one recording from measured heart rate to reconstructed P and P_sp."""

from __future__ import annotations

from baroinv.baroreflex.run.plotting import plot_estimates, save_figure


def plot_reconstruction(recording, estimates, path, title: str | None = None,
                        fmt: str | None = None, events=None):
    """Write the figure of :func:`baroinv.baroreflex.run.plotting.plot_estimates`, with protocol
    ``events`` [(t [s], label)] marked; returns its path."""
    return save_figure(plot_estimates(estimates, recording, title=title, events=events),
                       path, fmt)
