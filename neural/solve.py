"""``solve --method piisne``: apply a trained checkpoint to a recording (no retraining).

Without ``weights`` the amortized checkpoint shipped in the package is used
(``baroinv.neural.amortized_checkpoint.shipped_weights``). A given checkpoint says its kind:

    amortized   the model parameters ([params], or calibrated per recording) are the
                network's inputs; outside its training prior the estimate is FAILED, its
                message naming them (the command line refuses such a [params] up front)
    faithful    trained on recordings with fixed parameters, which are used as they are;
                a different [params] table is an error rather than silently ignored
"""

from __future__ import annotations

import os
from dataclasses import asdict, dataclass, field

from baroinv.baroreflex.data.recording import Recording
from baroinv.baroreflex.estimators.conformal import ConformalBand
from baroinv.baroreflex.model.left_inverse import Margins
from baroinv.baroreflex.model.parameters import Parameters
from baroinv.neural.amortized_bands import attach_band
from baroinv.neural.checkpoint import KIND_AMORTIZED, checkpoint_kind

_MODELS: dict = {}


@dataclass(frozen=True)
class PIISNESolveConfig:
    """``weights``: the checkpoint (empty: the shipped amortized one); ``margins``: A_stab
    margins for the flags (None: the ones the network was trained with)."""

    weights: str = ""
    device: str = "auto"
    margins: Margins | None = None
    band: ConformalBand = field(default_factory=ConformalBand)

    def __post_init__(self):
        if isinstance(self.margins, dict):  # a [piisne.margins] table
            object.__setattr__(self, "margins", Margins(**self.margins))

    def to_dict(self) -> dict:
        return asdict(self)


def weights_path(cfg: PIISNESolveConfig) -> str:
    from baroinv.neural.amortized_checkpoint import shipped_weights

    return cfg.weights or os.fspath(shipped_weights())


def load_cached(path: str, device: str = "auto"):
    """The model in ``path`` (either kind), loaded once per process."""
    return _load(path, device)[1]


def _load(path: str, device: str):
    """(kind, model) of ``path``, cached on (path, mtime, device)."""
    key = (os.path.abspath(path), os.path.getmtime(path) if os.path.exists(path) else 0, device)
    if key not in _MODELS:
        _MODELS.clear()
        kind = checkpoint_kind(path)
        if kind == KIND_AMORTIZED:
            from baroinv.neural.amortized import AmortizedPIISNE

            _MODELS[key] = kind, AmortizedPIISNE.load(path, device)
        else:
            from baroinv.neural.estimator import PIISNE

            _MODELS[key] = kind, PIISNE.load(path, device)
    return _MODELS[key]


def check_weights(cfg: PIISNESolveConfig) -> str:
    """Load the checkpoint once (raises CheckpointError naming the file); -> its kind."""
    return _load(weights_path(cfg), cfg.device)[0]


def estimate(recording: Recording, params: Parameters | None = None,
             config: PIISNESolveConfig | None = None):
    cfg = config or PIISNESolveConfig()
    path = weights_path(cfg)
    kind, model = _load(path, cfg.device)
    if kind == KIND_AMORTIZED:
        est = model.estimate(recording, params or Parameters(), margins=cfg.margins)
        attach_band(est, recording, cfg.band)
    else:
        if params is not None and params != Parameters() and params != model.params:
            raise ValueError(f"{path} was trained with other model parameters than [params]")
        est = model.estimate(recording, margins=cfg.margins)
    est.extra["weights"] = os.path.abspath(path)
    return est


def estimate_amortized(recording: Recording, params: Parameters | None = None,
                       config: PIISNESolveConfig | None = None):
    """``--method piisne_amortized``: the amortized network only (the shipped checkpoint unless
    ``weights`` names another amortized one); the estimate carries this method's name."""
    cfg = config or PIISNESolveConfig()
    kind, _ = _load(weights_path(cfg), cfg.device)
    if kind != KIND_AMORTIZED:
        raise ValueError(f"{weights_path(cfg)} is a {kind} checkpoint; piisne_amortized needs "
                         "an amortized one (baroinv train-amortized), or use --method piisne")
    est = estimate(recording, params, cfg)
    est.method = "piisne_amortized"
    return est
