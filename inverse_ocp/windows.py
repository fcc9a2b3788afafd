"""Overlapping windows for long recordings, blended linearly over each overlap."""

from __future__ import annotations

import numpy as np


def window_plan(N: int, window: int, overlap: int) -> list[tuple[int, int]]:
    """(start, stop) of the fewest equal windows of at most ``window`` samples that cover
    0..N with at least ``overlap`` samples shared by neighbours, spread evenly (so no
    stretch is solved more often than the overlaps need; one NLP size serves them all)."""
    if N <= window:
        return [(0, N)]
    n = -(-(N - overlap) // (window - overlap))
    size = -(-(N + (n - 1) * overlap) // n)
    starts = [round(i * (N - size) / (n - 1)) for i in range(n)]
    return [(a, a + size) for a in starts]


def blend_weights(plan: list[tuple[int, int]], N: int) -> list[np.ndarray]:
    """Per-window weights (a partition of unity): linear ramps where windows overlap."""
    weights = []
    for i, (a, b) in enumerate(plan):
        w = np.ones(b - a)
        if i > 0 and (ov := plan[i - 1][1] - a) > 0:
            w[:ov] = np.linspace(0.0, 1.0, ov + 2)[1:-1]
        if i < len(plan) - 1 and (ov := b - plan[i + 1][0]) > 0:
            w[-ov:] = np.linspace(1.0, 0.0, ov + 2)[1:-1]
        weights.append(w)
    total = np.zeros(N)
    for (a, b), w in zip(plan, weights, strict=True):
        total[a:b] += w
    return [w / total[a:b] for (a, b), w in zip(plan, weights, strict=True)]
