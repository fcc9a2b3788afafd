"""Checkpoint of the amortized network: one file with the kind, architecture, weights, the
parameter prior it was trained on, the preprocessing, the training config and a summary.

Same container as the faithful checkpoint (``baroinv.neural.checkpoint``: ``format``
"baroinv-piisne", saved atomically, loaded with ``weights_only=True``) with ``kind``
"amortized" and its own ``version``; loading checks all of it and fails with
:class:`~baroinv.neural.checkpoint.CheckpointError` naming the file and the problem.
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

from baroinv.baroreflex.data.atomic import atomic_path
from baroinv.neural.checkpoint import FORMAT, KIND_AMORTIZED, CheckpointError, read_blob
from baroinv.neural.prior import ParameterPrior
from baroinv.neural.windowed import WindowedNet

VERSION = 1
SHIPPED_NAME = "amortized.pt"


def shipped_weights() -> Path:
    """The checkpoint that ships inside the package (``neural/weights/amortized.pt``)."""
    return Path(str(resources.files("baroinv.neural") / "weights" / SHIPPED_NAME))


def save_amortized(path, net: WindowedNet, prior: ParameterPrior, preprocess: dict,
                   config: dict, info: dict) -> None:
    import torch

    blob = {"format": FORMAT, "kind": KIND_AMORTIZED, "version": VERSION,
            "architecture": net.architecture(),
            "state_dict": {k: v.detach().cpu() for k, v in net.state_dict().items()},
            "prior": prior.to_dict(), "preprocess": preprocess, "config": config,
            "info": info}
    with atomic_path(path) as tmp:
        torch.save(blob, tmp)


def load_amortized(path, device="cpu") -> dict:
    """-> dict with ``net`` (WindowedNet, eval mode), ``prior``, ``preprocess``, ``config``,
    ``info``, ``path``."""
    path = Path(path)
    blob = read_blob(path, device)
    if blob.get("kind") != KIND_AMORTIZED:
        raise CheckpointError(f"{path}: a faithful (per-recording) PIISNE checkpoint, not an "
                              "amortized one")
    if blob.get("version") != VERSION:
        raise CheckpointError(f"{path}: amortized checkpoint version {blob.get('version')} "
                              f"(this baroinv reads {VERSION})")
    try:
        arch = blob["architecture"]
        net = WindowedNet(int(arch["width"]), tuple(int(d) for d in arch["dilations"]),
                          bool(arch["causal"]), int(arch.get("n_context", 0))).to(device)
        net.load_state_dict(blob["state_dict"])
        spread = {k: float(v) for k, v in blob["prior"]["spread"].items()}
        prior = ParameterPrior(spread=spread, eps_deg=float(blob["prior"]["eps_deg"]))
        prior.bounds()
    except (KeyError, RuntimeError, TypeError, ValueError, AttributeError) as err:
        raise CheckpointError(f"{path}: mismatched contents ({str(err).splitlines()[0]})") \
            from None
    net.eval()
    return {"net": net, "prior": prior, "preprocess": blob.get("preprocess", {}),
            "config": blob.get("config", {}), "info": blob.get("info", {}),
            "path": os.fspath(path)}
