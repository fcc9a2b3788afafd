"""The amortized (windowed) PIISNE network: a dilated temporal convolution over a window of
the preprocessed heart rate, conditioned on the model parameters.

Inputs, per sample (channels, all dimensionless):

    h       = (H - 100) / 15                       H the lightly smoothed heart rate [bpm]
    p_qs    = (P_qs - 100) / 20                    the quasi-static inverse of H
    psp_qs  = (Psp_qs - 100) / 20                  (``baroinv.neural.quasi_static``)
    l_qs    = logit(s_qs) / 3

and the ten model parameters, each mapped to [-1, 1] across the training prior
(``baroinv.neural.prior``), with (``n_context`` > 0) the recording-level context of
``baroinv.neural.context`` (noise level, band powers, noise colour), which scale and shift every
block's
features (FiLM). The outputs are
corrections to the backbone,

    H_hat   = H + 5 o_H          [bpm]      (the denoised heart rate)
    P_hat   = P_qs + 10 o_P      [mmHg]
    Psp_hat = Psp_qs + 10 o_Psp  [mmHg]
    s_hat   = sigma(alpha_sp (P_hat - Psp_hat))     (the model's own definition of s)

Layers: 1x1 lift to ``width`` channels; residual blocks of a kernel-3 convolution with
dilation 1, 2, 4, ..., FiLM, SiLU, 1x1 mix; a 1x1 head. Convolutions are "valid": the input
is padded once by repeating its edge samples (``receptive_padding``), centred (R samples on
each side, R = sum of dilations) or causal (2R before, none after), so a crop of a long
sequence gives exactly the outputs of the whole sequence.

Total time derivatives: every layer is differentiated along the window
(:meth:`WindowedNet.forward_with_tangent`), d out[n]/dt = sum_k d out[n] / d x[n+k] . dx/dt[n+k]
with dx/dt the inputs' time derivatives (the features' chain rule on dH/dt of the
smoothing filter), in one forward pass. These are what L_dyn compares with the model's
right-hand side.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F
from baroinv.neural.quasi_static import quasi_static
from torch import nn

N_FEATURES = 4
N_PARAMS = 10
H_SCALE_OUT, P_SCALE_OUT = 5.0, 10.0


def features(H_bpm: torch.Tensor, p) -> torch.Tensor:
    """Input channels (..., 4, T) from the smoothed heart rate (..., T) [bpm] and parameters
    ``p`` (attributes broadcasting against H, e.g. :class:`TorchParams` of shape (B, 1))."""
    s, P, Psp = quasi_static(H_bpm / 60.0, p, xp=torch)
    return torch.stack([(H_bpm - 100.0) / 15.0, (P - 100.0) / 20.0, (Psp - 100.0) / 20.0,
                        torch.log(s / (1.0 - s)) / 3.0], dim=-2)


def features_with_tangent(H_bpm, dH_bpm, p):
    """(features, their time derivatives) given H [bpm] and dH/dt [bpm/s]: the chain rule
    d feature/dt = d feature/dH * dH/dt, with the pointwise d feature/dH by autograd (in
    float64, then cast back). The inputs carry no gradient (they are data)."""
    with torch.enable_grad():
        h = H_bpm.detach().double().requires_grad_(True)
        pd = TorchParams({k: v.double() for k, v in vars(p).items()})
        x = features(h, pd)
        slopes = [torch.autograd.grad(x[..., k, :].sum(), h, retain_graph=k < N_FEATURES - 1)[0]
                  for k in range(N_FEATURES)]
    dx = torch.stack(slopes, dim=-2) * dH_bpm.double().unsqueeze(-2)
    return x.detach().to(H_bpm.dtype), dx.to(H_bpm.dtype)


def backbone(x: torch.Tensor, tangent: bool = False) -> dict:
    """H [bpm], P_qs, Psp_qs [mmHg] back from the feature channels (..., 4, T); with
    ``tangent`` the channels are time derivatives and so is the result (no offsets)."""
    c = 0.0 if tangent else 100.0
    return {"H": c + 15.0 * x[..., 0, :], "P": c + 20.0 * x[..., 1, :],
            "Psp": c + 20.0 * x[..., 2, :]}


class TorchParams:
    """Model parameters as tensors of shape (B, 1) (one row per recording), with the derived
    ``H0`` [s^-1] and ``b``: what the model equations read, for batched physics terms."""

    def __init__(self, values, names=None):
        """``values``: a (B, 10) tensor in the order ``names``, or a dict of the fields."""
        if isinstance(values, dict):
            for name, v in values.items():
                setattr(self, name, v)
            return
        for k, name in enumerate(names):
            setattr(self, name, values[:, k:k + 1])
        self.H0 = self.H0_bpm / 60.0
        self.b = self.DeltaV / self.C_a

    @classmethod
    def of(cls, params_list, device=None, dtype=torch.float32) -> TorchParams:
        from baroinv.neural.prior import NAMES

        rows = [[getattr(p, k) for k in NAMES] for p in params_list]
        return cls(torch.tensor(rows, dtype=dtype, device=device), NAMES)


def _silu_with_tangent(z, dz):
    """SiLU z sigma(z) and its tangent sigma(z) (1 + z (1 - sigma(z))) dz."""
    sig = torch.sigmoid(z)
    return z * sig, sig * (1.0 + z * (1.0 - sig)) * dz


class WindowedNet(nn.Module):
    """Dilated residual temporal CNN with FiLM conditioning on the parameters."""

    def __init__(self, width: int = 32, dilations=(1, 2, 4, 8, 16, 32), causal: bool = False,
                 n_context: int = 0):
        super().__init__()
        self.width, self.dilations, self.causal = int(width), tuple(dilations), bool(causal)
        self.n_context = int(n_context)
        self.lift = nn.Conv1d(N_FEATURES, width, 1)
        self.convs = nn.ModuleList(nn.Conv1d(width, width, 3, dilation=d) for d in dilations)
        self.mixes = nn.ModuleList(nn.Conv1d(width, width, 1) for _ in dilations)
        self.film = nn.Linear(N_PARAMS + self.n_context, 2 * width * len(dilations))
        self.head = nn.Conv1d(width, 3, 1)
        nn.init.zeros_(self.film.weight)
        nn.init.zeros_(self.film.bias)
        nn.init.zeros_(self.head.weight)
        nn.init.zeros_(self.head.bias)

    def architecture(self) -> dict:
        return {"width": self.width, "dilations": list(self.dilations), "causal": self.causal,
                "n_context": self.n_context}

    @property
    def half_width(self) -> int:
        """R = sum of dilations: samples each kernel-3 stack reaches on one side."""
        return sum(self.dilations)

    def receptive_padding(self) -> tuple[int, int]:
        """(before, after) samples of input context each output needs."""
        R = self.half_width
        return (2 * R, 0) if self.causal else (R, R)

    def pad(self, x: torch.Tensor) -> torch.Tensor:
        """Extend a sequence (B, C, T) by repeating its edge samples (the input padding)."""
        return F.pad(x, self.receptive_padding(), mode="replicate")

    def _crop(self, x, d):
        return x[..., 2 * d:] if self.causal else x[..., d:-d]

    def forward_with_tangent(self, x, dx, theta):
        """Padded inputs x, dx/dt (B, 4, T + sum(padding)), conditioning theta (B, 10 +
        n_context: the normalised parameters, then the recording's context) -> outputs o and
        do/dt (B, 3, T)."""
        film = self.film(theta).view(theta.shape[0], len(self.dilations), 2, self.width, 1)
        z, dz = self.lift(x), F.conv1d(dx, self.lift.weight)
        for k, (conv, mix) in enumerate(zip(self.convs, self.mixes, strict=True)):
            d = conv.dilation[0]
            scale, shift = 1.0 + film[:, k, 0], film[:, k, 1]
            a = conv(z) * scale + shift
            da = F.conv1d(dz, conv.weight, dilation=d) * scale
            a, da = _silu_with_tangent(a, da)
            z = self._crop(z, d) + mix(a)
            dz = self._crop(dz, d) + F.conv1d(da, mix.weight)
        return self.head(z), F.conv1d(dz, self.head.weight)

    def forward(self, x, theta):
        film = self.film(theta).view(theta.shape[0], len(self.dilations), 2, self.width, 1)
        z = self.lift(x)
        for k, (conv, mix) in enumerate(zip(self.convs, self.mixes, strict=True)):
            a = conv(z) * (1.0 + film[:, k, 0]) + film[:, k, 1]
            z = self._crop(z, conv.dilation[0]) + mix(F.silu(a))
        return self.head(z)

    def unpadded(self, x_padded):
        """The samples of a padded sequence that the outputs align with."""
        before, after = self.receptive_padding()
        return x_padded[..., before:x_padded.shape[-1] - after]


def conditioning(net: WindowedNet, prior, params, context, device,
                 dtype=torch.float32) -> torch.Tensor:
    """The FiLM input (B, 10 + n_context): normalised parameters, then (when the network
    takes it) each recording's context (B, N_CONTEXT)."""
    rows = np.stack([prior.normalise(p) for p in params])
    if net.n_context:
        rows = np.concatenate([rows, np.asarray(context, float).reshape(len(params), -1)],
                              axis=1)
    return torch.as_tensor(rows, dtype=dtype, device=device)


def to_physical(o, do, x, dx) -> dict:
    """Outputs (B, 3, T) and tangents + unpadded features/tangents (B, 4, T) -> H_hat [bpm],
    P_hat, Psp_hat [mmHg] and their time derivatives [bpm/s, mmHg/s]."""
    base, dbase = backbone(x), backbone(dx, tangent=True)
    return {"H": base["H"] + H_SCALE_OUT * o[:, 0], "P": base["P"] + P_SCALE_OUT * o[:, 1],
            "Psp": base["Psp"] + P_SCALE_OUT * o[:, 2],
            "dH": dbase["H"] + H_SCALE_OUT * do[:, 0],
            "dP": dbase["P"] + P_SCALE_OUT * do[:, 1],
            "dPsp": dbase["Psp"] + P_SCALE_OUT * do[:, 2]}
