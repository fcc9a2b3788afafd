"""PIISNE as an estimator: ``fit(recordings) -> self``, ``estimate(recording) -> Estimate``.

The learned inverse is amortised: once trained, it is applied to any recording without
solving. The network sees (t_norm, h_norm). Time carries no meaning across subjects, so the
default ``time_input = "none"`` feeds t_norm = 0 in training and inference (the model is a
function of the filtered heart rate alone, with total derivatives through dh_norm/dt);
``"normalised"`` (the paper's) is kept for the verbatim protocol. The choice was made by
measurement (README, "PIISNE").
"""

from __future__ import annotations

import time

import numpy as np
import torch
from baroinv.baroreflex.data.recording import Recording
from baroinv.baroreflex.estimators.finish import finish_estimate
from baroinv.baroreflex.estimators.result import Estimate
from baroinv.baroreflex.model.left_inverse import Margins
from baroinv.baroreflex.model.parameters import Parameters
from baroinv.neural import losses as L
from baroinv.neural.checkpoint import load_checkpoint, save_checkpoint
from baroinv.neural.inputs import make_inputs
from baroinv.neural.network import to_physical
from baroinv.neural.train import PIISNEConfig, fit_network, pick_device

METHOD = "piisne"


class PIISNE:
    """The physics-informed input-state neural estimator."""

    def __init__(self, config: PIISNEConfig | None = None, params: Parameters | None = None):
        self.config = config or PIISNEConfig()
        self.params = params or Parameters()
        self.net = None
        self.normalisation = None
        self.info: dict = {}

    def fit(self, recordings, progress: bool = True) -> PIISNE:
        if isinstance(recordings, Recording):
            recordings = [recordings]
        recordings = list(recordings)
        self.net, self.normalisation, self.info = fit_network(
            recordings, self.config, self.params, progress)
        H = np.concatenate([r.H[: self.config.train_samples] for r in recordings])
        self.info["train_H_range"] = (float(np.percentile(H, 0.5)),
                                      float(np.percentile(H, 99.5)))
        return self

    def save(self, path) -> None:
        self._require_fitted()
        save_checkpoint(path, self.net, self.normalisation, self.params, self.config.to_dict(),
                        self.info)

    @classmethod
    def load(cls, path, device: str = "auto") -> PIISNE:
        from baroinv.baroreflex.config import from_mapping

        ck = load_checkpoint(path, pick_device(device))
        self = cls(from_mapping(PIISNEConfig, ck["config"]), ck["params"])
        self.net, self.normalisation, self.info = ck["net"], ck["normalisation"], ck["info"]
        return self

    def _require_fitted(self):
        if self.net is None:
            raise RuntimeError("PIISNE is not fitted: call fit() or PIISNE.load()")

    def predict_arrays(self, recording: Recording) -> dict:
        """Network outputs on ``recording``: t, H, P, Psp, s, Y, D (bpm, mmHg, s^-2)."""
        self._require_fitted()
        cfg, norm, p = self.config, self.normalisation, self.params
        inp = make_inputs(recording, norm, cfg.preprocess, cfg.filter_window_s, cfg.time_input)
        dev = next(self.net.parameters()).device
        x = torch.as_tensor(inp.x, dtype=torch.float32, device=dev)
        v = torch.as_tensor(inp.dx_dt, dtype=torch.float32, device=dev)
        with torch.no_grad():
            out, dout = self.net.forward_with_tangent(x, v)
            H, P, Psp = to_physical(out, norm.H_mean, norm.H_std)
            ph = L.physics(H, P, Psp, norm.H_std * dout[:, 0], p)
        arr = {k: t.double().cpu().numpy() for k, t in
               {"H": H, "P": P, "Psp": Psp, "s": ph["s"], "Y": ph["Y"], "D": ph["D"]}.items()}
        arr["t"] = inp.t
        arr["H_filtered"] = inp.H_filtered
        return arr

    def estimate(self, recording: Recording, params: Parameters | None = None, config=None,
                 *, margins: Margins | None = None) -> Estimate:
        """P and P_sp of ``recording``, in the registry's call shape: a faithful network
        carries its model parameters, so ``params`` must be None or those it was trained
        with; ``config``: any config with a ``margins`` field (e.g. the piisne method's).
        Flags against ``margins`` (default: the config's, else the training config's)."""
        if params is not None and params != self.params:
            raise ValueError("this network was trained with other model parameters than the "
                             "ones given: a faithful PIISNE carries its own")
        margins = margins or getattr(config, "margins", None)
        start = time.perf_counter()
        a = self.predict_arrays(recording)
        seconds = time.perf_counter() - start
        lo, hi = self.info.get("train_H_range", (np.nan, np.nan))
        outside = float(np.mean((a["H_filtered"] < lo) | (a["H_filtered"] > hi)))
        return finish_estimate(
            recording, method=METHOD, t=a["t"], H=a["H"], P=a["P"], Psp=a["Psp"], s=a["s"],
            Y=a["Y"], params=self.params, margins=margins or self.config.margins,
            config=self.config, seconds=seconds,
            extra={"frac_outside_training_H_range": outside,
                   "training": {k: v for k, v in self.info.items() if k != "history"}})
