"""Amortized PIISNE as an estimator: trained once on simulations
(``baroinv.neural.windowed_train``),
applied to any recording with any parameters inside its training prior, without training.

    estimate(recording, params) -> Estimate      (t on the network's 5 Hz grid)

The parameters (nominal, ``[params]`` or calibrated) are the network's inputs; parameters
outside the prior are refused, never extrapolated: :meth:`AmortizedPIISNE.estimate` then
returns a FAILED estimate naming the parameters (:meth:`~AmortizedPIISNE.predict_arrays`
raises ``ValueError``, ``ParameterPrior.check``). Samples whose
quasi-static s of the input heart rate falls outside the training band [0.05, 0.95] (the
truth's band in every training draw) are counted in ``frac_input_outside_training_band``
and make the status "success_with_flags"; so does a recording whose context (noise level,
band powers, noise colour: ``baroinv.neural.context``) lies outside the range the training set
covered (the network then sees the nearest trained value).
"""

from __future__ import annotations

import time

import numpy as np
import torch
from baroinv.baroreflex.data.recording import Recording
from baroinv.baroreflex.estimators.finish import finish_estimate
from baroinv.baroreflex.estimators.result import Estimate, Status, failed_estimate
from baroinv.baroreflex.model.left_inverse import Margins
from baroinv.baroreflex.model.parameters import Parameters
from baroinv.neural import losses as L
from baroinv.neural.amortized_checkpoint import load_amortized, save_amortized
from baroinv.neural.context import UNITS, context_report, in_units
from baroinv.neural.prior import ParameterPrior
from baroinv.neural.train import pick_device
from baroinv.neural.windowed import TorchParams, WindowedNet, conditioning, features, to_physical
from baroinv.neural.windowed_data import input_preprocessing, smoothed_input

METHOD = "piisne"
KIND = "amortized"
TRAINING_S_BAND = (0.05, 0.95)


class AmortizedPIISNE:
    """A trained :class:`~baroinv.neural.windowed.WindowedNet` and the prior it was trained on."""

    def __init__(self, net: WindowedNet, prior: ParameterPrior, config: dict | None = None,
                 info: dict | None = None, margins: Margins | None = None):
        self.net, self.prior = net.eval(), prior
        self.config, self.info = config or {}, info or {}
        self.margins = margins or Margins()

    @classmethod
    def load(cls, path, device: str = "auto") -> AmortizedPIISNE:
        ck = load_amortized(path, pick_device(device))
        return cls(ck["net"], ck["prior"], ck["config"], ck["info"])

    def save(self, path) -> None:
        save_amortized(path, self.net, self.prior, input_preprocessing().to_dict(),
                       self.config, self.info)

    def predict_arrays(self, recording: Recording, params: Parameters | None = None) -> dict:
        """t [s], H_in (smoothed input), H_hat [bpm], P, Psp [mmHg], s, Y [s^-2], D."""
        p = params or Parameters()
        self.prior.check(p, f"{recording.name}: ")
        t, H_in, _, context = smoothed_input(recording)
        dev = next(self.net.parameters()).device
        f = torch.float32
        context = context[:self.net.n_context]  # a network trained on fewer features
        theta = conditioning(self.net, self.prior, [p], self.clipped(context)[None], dev)
        with torch.no_grad():
            x = features(torch.as_tensor(H_in[None], dtype=torch.float64, device=dev),
                         TorchParams.of([p], device=dev, dtype=torch.float64)).to(f)
            o = self.net(self.net.pad(x), theta)
            out = to_physical(o, torch.zeros_like(o), x, torch.zeros_like(x))
        arr = {k: out[k][0].double().cpu().numpy() for k in ("H", "P", "Psp")}
        # dH_hat/dt for Y by central differences of the output sequence: the total
        # derivative along the window to O(dt^2) at half the cost of the tangent pass
        dH = np.gradient(arr["H"], t)
        ph = L.physics(*(torch.as_tensor(arr[k]) for k in ("H", "P", "Psp")),
                       torch.as_tensor(dH), p)
        arr.update({k: ph[k].numpy() for k in ("s", "Y", "D")})
        arr["s_qs"] = 1.0 / (1.0 + np.exp(-3.0 * x[0, 3].double().cpu().numpy()))
        arr.update(t=t, H_in=H_in, context=context)
        return arr

    def clipped(self, context: np.ndarray) -> np.ndarray:
        """The context held inside the range seen in training: beyond it the network sees
        the nearest trained value rather than a linear extrapolation of its FiLM (and the
        estimate is flagged, :meth:`context_outside_training`)."""
        rng = self.info.get("context_range")
        return np.clip(context, rng["low"], rng["high"]) if rng else context

    def context_outside_training(self, context) -> list[str]:
        """Which of a recording's context values (``baroinv.neural.context``) lie outside the range
        seen in training, as readable notes (empty when inside, or for a network without
        context)."""
        rng = self.info.get("context_range")
        if not self.net.n_context or not rng:
            return []
        out = []
        for name, c, lo, hi in zip(rng["names"], context, rng["low"], rng["high"],
                                   strict=True):
            if not lo <= c <= hi:
                v, a, b = (in_units(name, x) for x in (c, lo, hi))
                unit = f" {UNITS[name]}" if UNITS[name] else ""
                out.append(f"{name} {v:.3g}{unit} outside the training range [{a:.3g}, {b:.3g}]")
        return out

    def estimate(self, recording: Recording, params: Parameters | None = None, config=None,
                 *, margins: Margins | None = None) -> Estimate:
        """P and P_sp of ``recording`` with model parameters ``params``, in the registry's
        call shape; ``config``: any config with a ``margins`` field (e.g. the piisne
        method's). Flags against ``margins`` (default: the config's, else the training
        margins). Parameters outside the training prior give a FAILED estimate (on the
        recording's t [s]) whose message names them."""
        margins = margins or getattr(config, "margins", None)
        p = params or Parameters()
        start = time.perf_counter()
        outside_prior = self.prior.violations(p)
        if outside_prior:
            return failed_estimate(
                recording.t, method=METHOD, params=p, config={"kind": KIND, **self.config},
                seconds=time.perf_counter() - start, extra={"kind": KIND},
                message=f"parameters outside the amortized network's training prior: "
                f"{'; '.join(outside_prior)} (use faithful PIISNE, trained on the recording, "
                "or another method)")
        a = self.predict_arrays(recording, p)
        seconds = time.perf_counter() - start
        lo, hi = TRAINING_S_BAND
        outside = float(np.mean((a["s_qs"] < lo) | (a["s_qs"] > hi)))
        notes = [f"{100 * outside:.1f} % of samples outside the training band of the heart "
                 "rate"] if outside > 0 else []
        notes += self.context_outside_training(a["context"])
        est = finish_estimate(
            recording, method=METHOD, t=a["t"], H=a["H"], P=a["P"], Psp=a["Psp"], s=a["s"],
            Y=a["Y"], params=p, margins=margins or self.margins,
            config={"kind": KIND, **self.config}, seconds=seconds, message="; ".join(notes),
            extra={"kind": KIND, "frac_input_outside_training_band": outside,
                   "context": context_report(a["context"]),
                   "training": {k: v for k, v in self.info.items() if k != "history"}})
        if notes and est.status == Status.SUCCESS:
            est.status = Status.FLAGGED
        return est
