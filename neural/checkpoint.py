"""One checkpoint file: weights, normalisation, model parameters, config, training history.

Saved with ``torch.save`` (written to a temporary file, then renamed) and loaded with
``weights_only=True``; loading validates the format, version, architecture, that every
weight is finite and that the stored training config is valid, and fails
with :class:`CheckpointError` naming the file and the problem.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import torch
from baroinv.baroreflex.data.atomic import atomic_path
from baroinv.baroreflex.model.parameters import Parameters
from baroinv.neural.inputs import Normalisation
from baroinv.neural.network import LAYERS, PIISNENet

FORMAT = "baroinv-piisne"
VERSION = 1
#: ``kind`` of a checkpoint: "faithful" (this module; older files carry no kind) or
#: "amortized" (``baroinv.neural.amortized_checkpoint``).
KIND_FAITHFUL, KIND_AMORTIZED = "faithful", "amortized"


class CheckpointError(ValueError):
    pass


def _check_config(path, config) -> None:
    """The training config stored in a checkpoint must be a valid ``PIISNEConfig``."""
    from baroinv.baroreflex.config import ConfigError, from_mapping
    from baroinv.neural.train import PIISNEConfig

    if not isinstance(config, dict):
        raise CheckpointError(f"{path}: holds no training config (a checkpoint records the "
                              "config it was trained with)")
    try:
        from_mapping(PIISNEConfig, config, "config ")
    except ConfigError as err:
        raise CheckpointError(f"{path}: its training config is not valid ({err})") from None


def save_checkpoint(path, net: PIISNENet, norm: Normalisation, params: Parameters,
                    config: dict, info: dict) -> None:
    blob = {
        "format": FORMAT,
        "version": VERSION,
        "layers": list(net.layers),
        "state_dict": {k: v.detach().cpu() for k, v in net.state_dict().items()},
        "normalisation": norm.to_dict(),
        "params": params.to_dict(),
        "config": config,
        "info": info,
    }
    with atomic_path(path) as tmp:
        torch.save(blob, tmp)


def read_blob(path, device="cpu") -> dict:
    """The checkpoint's dict, checked to be a baroinv PIISNE file (either kind)."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: no such checkpoint file")
    try:
        blob = torch.load(path, map_location=device, weights_only=True)
    except Exception as err:  # corrupt, truncated, or not a torch file at all
        raise CheckpointError(f"{path}: not a readable checkpoint ({type(err).__name__})") from None
    if not isinstance(blob, dict) or blob.get("format") != FORMAT:
        raise CheckpointError(f"{path}: not a baroinv PIISNE checkpoint")
    return blob


def checkpoint_kind(path) -> str:
    """"faithful" or "amortized": which estimator ``path`` holds (raises if unreadable)."""
    kind = read_blob(path).get("kind", KIND_FAITHFUL)
    if kind not in (KIND_FAITHFUL, KIND_AMORTIZED):
        raise CheckpointError(f"{path}: unknown checkpoint kind {kind!r}")
    return kind


def load_checkpoint(path, device="cpu") -> dict:
    """-> dict with ``net`` (PIISNENet, eval mode), ``normalisation``, ``params``, ``config``,
    ``info``."""
    path = Path(path)
    blob = read_blob(path, device)
    if blob.get("kind", KIND_FAITHFUL) != KIND_FAITHFUL:
        raise CheckpointError(f"{path}: an {blob.get('kind')} PIISNE checkpoint, not a "
                              "faithful (per-recording) one")
    if blob.get("version") != VERSION:
        raise CheckpointError(f"{path}: checkpoint version {blob.get('version')} "
                              f"(this baroinv reads {VERSION})")
    if tuple(blob.get("layers", ())) != LAYERS:
        raise CheckpointError(f"{path}: architecture {blob.get('layers')} is not {list(LAYERS)}")
    net = PIISNENet().to(device)
    try:
        net.load_state_dict(blob["state_dict"])
        norm = Normalisation(**blob["normalisation"])
        params = Parameters.from_dict(blob["params"])
    except (KeyError, RuntimeError, TypeError, ValueError) as err:
        raise CheckpointError(f"{path}: mismatched contents ({str(err).splitlines()[0]})") \
            from None
    for name, tensor in net.state_dict().items():
        if not bool(torch.isfinite(tensor).all()):
            bad = int((~torch.isfinite(tensor)).sum())
            raise CheckpointError(f"{path}: {bad} weight(s) of {name} are not finite (NaN or "
                                  "inf); the model cannot give an estimate")
    values = norm.to_dict()
    if not all(isinstance(v, int | float) and math.isfinite(v) for v in values.values()) \
            or not norm.H_std > 0 or not norm.t_span > 0:
        raise CheckpointError(f"{path}: normalisation {values} is not usable (finite numbers, "
                              "H_std > 0 and t_span > 0 needed)")
    _check_config(path, blob.get("config"))
    net.eval()
    return {"net": net, "normalisation": norm, "params": params, "config": blob["config"],
            "info": blob.get("info", {}), "path": os.fspath(path)}
