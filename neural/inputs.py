"""Network inputs from a recording: t_norm, h_norm and their time derivatives.

    h_norm = (H_f - H_mean) / H_std, H_f the heart rate low-passed by the shared
             preprocessing with a ``filter_window_s`` Savitzky-Golay window (the cut-off
             of h_norm matters most: measured in ``comparisons/bench/piisne.py``)
    t_norm = (t - t_start) / t_span of the training window ("normalised" time input), or 0
             for every sample ("none": the amortised mode, see estimator.py)
    dh_norm/dt by finite differences (numpy.gradient) of the filtered signal
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

import numpy as np
from baroinv.baroreflex.data.recording import Recording
from baroinv.baroreflex.estimators.preprocess import PreprocessConfig, filter_heart_rate


@dataclass(frozen=True)
class Normalisation:
    H_mean: float
    H_std: float
    t_start: float
    t_span: float

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass
class Inputs:
    t: np.ndarray  # s
    x: np.ndarray  # (N, 2): t_norm, h_norm
    dx_dt: np.ndarray  # (N, 2): d t_norm/dt, d h_norm/dt  [s^-1]
    H: np.ndarray  # measured (despiked) H on the grid, bpm
    H_filtered: np.ndarray  # bpm


def filtered(rec: Recording, pre: PreprocessConfig, window_s: float):
    return filter_heart_rate(rec, replace(pre, savgol_window_s=window_s))


def normalisation_from(recs: list[Recording], pre: PreprocessConfig,
                       window_s: float) -> Normalisation:
    """Mean and std of the filtered H pooled over ``recs``; time span of the first."""
    fs = [filtered(r, pre, window_s) for r in recs]
    H = 60.0 * np.concatenate([f.H for f in fs])
    t = fs[0].t
    return Normalisation(float(H.mean()), float(max(H.std(), 1e-3)), float(t[0]),
                         float(max(t[-1] - t[0], 1e-9)))


def make_inputs(rec: Recording, norm: Normalisation, pre: PreprocessConfig, window_s: float,
                time_input: str) -> Inputs:
    f = filtered(rec, pre, window_s)
    H_f = 60.0 * f.H
    h = (H_f - norm.H_mean) / norm.H_std
    dh = np.gradient(h, f.t)
    if time_input == "normalised":
        tn = (f.t - norm.t_start) / norm.t_span
        dtn = np.full_like(tn, 1.0 / norm.t_span)
    else:
        tn = np.zeros_like(f.t)
        dtn = np.zeros_like(f.t)
    return Inputs(f.t, np.column_stack([tn, h]), np.column_stack([dtn, dh]), f.H_despiked, H_f)
