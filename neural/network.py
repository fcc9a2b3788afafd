"""The paper's network: MLP [2, 10, 25, 40, 20, 10, 3], GELU, linear output.

Outputs o = (o_H, o_P, o_Psp) are scaled to physical units by
    H_hat = H_mean + H_std o_H     [bpm]   (mean/std of the training heart rate)
    P_hat = 100 + 25 o_P           [mmHg]
    Psp_hat = 100 + 25 o_Psp       [mmHg]
so that an untrained network starts near physiological values.
"""

from __future__ import annotations

import math

import torch
from torch import nn

_INV_SQRT2 = 1.0 / math.sqrt(2.0)
_INV_SQRT_2PI = 1.0 / math.sqrt(2.0 * math.pi)

LAYERS = (2, 10, 25, 40, 20, 10, 3)
P_CENTER, P_SCALE = 100.0, 25.0


class PIISNENet(nn.Module):
    def __init__(self, layers=LAYERS):
        super().__init__()
        mods = []
        for a, b in zip(layers[:-2], layers[1:-1], strict=True):
            mods += [nn.Linear(a, b), nn.GELU()]
        mods.append(nn.Linear(layers[-2], layers[-1]))
        self.body = nn.Sequential(*mods)
        self.layers = tuple(layers)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.body(x)

    def forward_with_tangent(self, x: torch.Tensor, v: torch.Tensor) -> tuple:
        """(net(x), J(x) v): outputs and their directional derivatives along v, row-wise.

        Forward-mode propagation written out for Linear/GELU (exact GELU derivative
        Phi(a) + a phi(a)); ordinary autograd differentiates through it. Tested equal to
        torch.func.jvp; about 5x cheaper here.
        """
        z, dz = x, v
        for layer in self.body:
            if isinstance(layer, nn.Linear):
                z, dz = layer(z), dz @ layer.weight.T
            else:
                cdf = 0.5 * (1.0 + torch.erf(z * _INV_SQRT2))
                pdf = torch.exp(-0.5 * z * z) * _INV_SQRT_2PI
                z, dz = z * cdf, (cdf + z * pdf) * dz
        return z, dz


def to_physical(o: torch.Tensor, H_mean: float, H_std: float) -> tuple:
    """Network outputs -> (H_hat [bpm], P_hat [mmHg], Psp_hat [mmHg])."""
    return (H_mean + H_std * o[..., 0], P_CENTER + P_SCALE * o[..., 1],
            P_CENTER + P_SCALE * o[..., 2])
