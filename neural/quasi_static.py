"""The quasi-steady inverse: the steady-state relations solved sample by sample.

Setting dH/dt = 0 and dP/dt = 0 in the model (``baroinv.baroreflex.model.equations``):

    Y    = -delta_H (H0 - H)                     [s^-2]  (Y with dH/dt = 0)
    s    = admissible root of Q(s, Y) = 0        (``baroinv.baroreflex.model.left_inverse``)
    P    = b H / a(s)                            [mmHg]  (dP/dt = 0)
    P_sp = P - logit(s) / alpha_sp               [mmHg]

It is the backbone of the amortized network (``baroinv.neural.windowed``): the network predicts the
correction to it. H is in s^-1 here. The relations are those of the ``static`` method
(:func:`baroinv.baroreflex.estimators.static.steady_state`), evaluated with numpy or torch.
"""

from __future__ import annotations

import numpy as np
from baroinv.baroreflex.estimators.static import steady_state

#: s is clipped to [S_CLIP, 1 - S_CLIP] before the logit, so a heart rate at or past the
#: edge of the reachable band gives a large but finite P_sp (and is flagged elsewhere).
S_CLIP = 1e-3


def quasi_static(H, p, xp=np) -> tuple:
    """(s, P [mmHg], P_sp [mmHg]) of the steady state holding heart rate ``H`` [s^-1].

    ``p`` may be :class:`baroinv.baroreflex.model.parameters.Parameters` or an object with the same
    attributes as arrays/tensors that broadcast against ``H``.
    """
    _, _, s, P, Psp = steady_state(H, p, S_CLIP, xp)
    return s, P, Psp
