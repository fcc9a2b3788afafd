"""Model parameters (paper Table 1) with their units."""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace

from baroinv.baroreflex.model.units import bpm_to_hz, hz_to_bpm


@dataclass(frozen=True)
class Parameters:
    """Nominal parameters of the Ottesen baroreflex model (paper Table 1).

    Attributes (units):
        R_a: minimum arterial resistance [mmHg s ml^-1].
        C_a: arterial compliance [ml mmHg^-1].
        DeltaV: stroke volume [ml].
        beta_H: sympathetic control of heart rate [s^-2].
        gamma: parasympathetic damping of beta_H [-].
        V_H: parasympathetic control of heart rate [s^-2].
        delta_H: heart-rate relaxation rate [s^-1].
        H0_bpm: intrinsic heart rate [bpm]; the model uses :attr:`H0` in s^-1.
        alpha: sympathetic effect on R_a [-].
        alpha_sp: slope of the baroreflex sigmoid [mmHg^-1].

    With H in s^-1 the table is consistent: equilibria give MAP 65-120 mmHg and
    HR 86-116 bpm for P_sp 60-140 mmHg.
    """

    R_a: float = 0.6
    C_a: float = 1.55
    DeltaV: float = 50.0
    beta_H: float = 0.84
    gamma: float = 0.2
    V_H: float = 1.17
    delta_H: float = 1.7
    H0_bpm: float = 100.0
    alpha: float = 1.3
    alpha_sp: float = 0.07

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            if not isinstance(value, int | float) or not value > 0:
                raise ValueError(f"parameter {f.name} must be a positive number, got {value!r}")

    @property
    def H0(self) -> float:
        """Intrinsic heart rate in the model's unit, beats per second."""
        return bpm_to_hz(self.H0_bpm)

    @property
    def b(self) -> float:
        """Pressure gain b = DeltaV / C_a [mmHg per beat]."""
        return self.DeltaV / self.C_a

    def reachable_band_hz(self) -> tuple[float, float]:
        """Heart rates the model can hold, [H0 - V_H/delta_H, H0 + beta_H/delta_H], in s^-1."""
        return self.H0 - self.V_H / self.delta_H, self.H0 + self.beta_H / self.delta_H

    def reachable_band_bpm(self) -> tuple[float, float]:
        """The reachable heart-rate band in bpm (about [58.7, 129.6] for nominal values)."""
        lo, hi = self.reachable_band_hz()
        return hz_to_bpm(lo), hz_to_bpm(hi)

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: dict) -> Parameters:
        known = {f.name for f in fields(cls)}
        unknown = set(data) - known
        if unknown:
            raise ValueError(f"unknown model parameter(s): {', '.join(sorted(unknown))}")
        return cls(**{k: float(v) for k, v in data.items()})

    def with_(self, **changes) -> Parameters:
        """A copy with some parameters changed."""
        return replace(self, **changes)
