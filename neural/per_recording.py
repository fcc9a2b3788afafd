"""``--method piisne_per_recording``: the paper's protocol, a network trained within each
recording on its first part and applied to the whole of it.

This is the faithful PIISNE of the paper (section VIII): no network is shipped for it; each
recording pays its own training (tens of seconds on a CPU). The estimate records the span it
was trained on (``extra["trained_on_s"]``, [t_first, t_last] in s), so a comparison scores
every method on the samples after it only. ``piisne`` is the shipped amortized network.

``piisne_no_li`` is the same protocol without the left-invertibility loss L_ID (the ablation
of paper section IX.A).
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field, replace

from baroinv.baroreflex.data.recording import Recording
from baroinv.baroreflex.estimators.result import Estimate, failed_estimate
from baroinv.baroreflex.model.parameters import Parameters
from baroinv.neural.train import PIISNEConfig


@dataclass(frozen=True)
class PerRecordingConfig:
    """``train_fraction``: the share of the recording's samples, from its start, that the
    network trains on (the paper: the first half); ``network``: the training settings
    (``train_samples`` is set from ``train_fraction``; its ``margins`` are the A_stab margins
    the network trains with and the estimate is flagged against)."""

    train_fraction: float = 0.5
    network: PIISNEConfig = field(default_factory=PIISNEConfig)

    def __post_init__(self):
        if not 0.0 < self.train_fraction <= 1.0:
            raise ValueError("train_fraction must be in (0, 1]")

    def to_dict(self) -> dict:
        return asdict(self)


def estimate(recording: Recording, params: Parameters | None = None,
             config: PerRecordingConfig | None = None, *, method: str = "piisne_per_recording"
             ) -> Estimate:
    """Train on the first ``train_fraction`` of ``recording``, estimate all of it; a training
    that collapses is a FAILED estimate saying so. ``seconds`` includes the training."""
    from baroinv.neural.estimator import PIISNE
    from baroinv.neural.train import TrainingCollapsed

    cfg = config or PerRecordingConfig()
    p = params or Parameters()
    n = int(len(recording) * cfg.train_fraction)
    network = replace(cfg.network, train_samples=n)
    start = time.perf_counter()
    try:
        model = PIISNE(network, p).fit(recording.slice(0, n), progress=False)
    except (TrainingCollapsed, ValueError) as err:
        return failed_estimate(recording.t, method=method, message=f"{recording.name}: {err}",
                               params=p, config=cfg, seconds=time.perf_counter() - start)
    est = model.estimate(recording)
    est.method = method
    est.extra["train_seconds"] = model.info["seconds"]
    est.extra["trained_on_s"] = [float(recording.t[0]), float(recording.t[n - 1])]
    est.seconds += model.info["seconds"]  # the compute of this estimate includes training
    return est


def estimate_without_li(recording: Recording, params: Parameters | None = None,
                        config: PerRecordingConfig | None = None) -> Estimate:
    """``--method piisne_no_li``: :func:`estimate` with a network trained without L_ID
    (whatever ``network.use_li_loss`` says: that is what this method is)."""
    cfg = config or PerRecordingConfig()
    cfg = replace(cfg, network=replace(cfg.network, use_li_loss=False))
    return estimate(recording, params, cfg, method="piisne_no_li")
