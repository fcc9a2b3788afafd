"""The amortized network's parameter prior and its domain-randomised training scenarios.

Prior: every model parameter is drawn independently and uniformly in nominal x (1 +- spread)
(``spread`` 0.30 for H0, DeltaV, delta_H, alpha_sp, beta_H, V_H; 0.20 for R_a, C_a, gamma,
alpha), and a draw is kept only if |D| along the model's curve stays >= ``eps_deg`` + 0.1
(otherwise A_stab would cut into model-consistent data; the mismatch scenario's rule).
The network is trained on draws from this box and :meth:`ParameterPrior.check` refuses
parameters outside it, so it is never used to extrapolate.

Scenarios: the slow and fast classes of ``baroinv.baroreflex.data.synthetic`` with ``draw_params``
overridden to draw from the prior (the set-point draws are the suite's own).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np
from baroinv.baroreflex.data.synthetic import Fast, Slow
from baroinv.baroreflex.model.left_inverse import D_range_on_curve
from baroinv.baroreflex.model.parameters import Parameters

WIDE = ("H0_bpm", "DeltaV", "delta_H", "alpha_sp", "beta_H", "V_H")
NAMES = tuple(Parameters.__dataclass_fields__)


def _default_spread() -> dict:
    return {k: (0.30 if k in WIDE else 0.20) for k in NAMES}


@dataclass(frozen=True)
class ParameterPrior:
    """Uniform box around ``nominal`` with per-parameter relative ``spread``; |D| >= eps_deg
    + 0.1 along the model's curve (s in [0.01, 0.99])."""

    spread: dict = field(default_factory=_default_spread)
    eps_deg: float = 1.9

    @property
    def nominal(self) -> Parameters:
        return Parameters()

    def bounds(self) -> dict:
        """{name: (low, high)} in the parameters' own units."""
        nom = self.nominal
        return {k: (getattr(nom, k) * (1 - s), getattr(nom, k) * (1 + s))
                for k, s in self.spread.items()}

    def draw(self, rng) -> Parameters:
        nom, names = self.nominal, list(self.spread)
        for _ in range(200):
            f = rng.uniform(-1.0, 1.0, size=len(names))
            p = nom.with_(**{k: float(getattr(nom, k) * (1 + self.spread[k] * x))
                             for k, x in zip(names, f, strict=True)})
            if D_range_on_curve(p, 0.01)[0] >= self.eps_deg + 0.1:
                return p
        raise RuntimeError("parameter prior: no admissible draw in 200 tries")

    def violations(self, p: Parameters) -> list[str]:
        """Human-readable reasons why ``p`` is outside the prior (empty when inside)."""
        out = []
        for k, (lo, hi) in self.bounds().items():
            v = getattr(p, k)
            if not lo * (1 - 1e-9) <= v <= hi * (1 + 1e-9):
                out.append(f"{k} = {v:g} outside the training range [{lo:.4g}, {hi:.4g}]")
        d = D_range_on_curve(p, 0.01)[0]
        if d < self.eps_deg + 0.1:
            out.append(f"min |D| along the model curve {d:.3f} < {self.eps_deg + 0.1:g}")
        return out

    def check(self, p: Parameters, where: str = "") -> None:
        bad = self.violations(p)
        if bad:
            raise ValueError(f"{where}parameters outside the amortized network's training "
                             f"prior: {'; '.join(bad)} (use faithful PIISNE, trained on the "
                             "recording, or another method)")

    def normalise(self, p: Parameters) -> np.ndarray:
        """Each parameter mapped to [-1, 1] across its prior range, in :data:`NAMES` order."""
        nom = self.nominal
        return np.array([(getattr(p, k) / getattr(nom, k) - 1.0) / self.spread[k]
                         for k in NAMES])

    def to_dict(self) -> dict:
        return asdict(self)


@dataclass(frozen=True)
class RandomisedSlow(Slow):
    """The suite's slow class, parameters drawn from the prior (``prior``)."""

    prior: ParameterPrior = field(default_factory=ParameterPrior)

    def draw_params(self, rng, nominal):
        return self.prior.draw(rng)


@dataclass(frozen=True)
class RandomisedFast(Fast):
    """The suite's fast class, parameters drawn from the prior (``prior``)."""

    prior: ParameterPrior = field(default_factory=ParameterPrior)

    def draw_params(self, rng, nominal):
        return self.prior.draw(rng)
