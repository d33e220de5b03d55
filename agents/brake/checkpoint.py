"""Brake-watch checkpoints: ``agents.train``'s verified file format (weights-only loading, a digest),
under the model name ``brake_net``, with the decision threshold chosen on validation episodes."""

from __future__ import annotations

import os
from typing import Any


from agents.brake.model import BrakeNet, BrakeNetConfig
from agents.dataclass_cli import as_dict, from_dict
from agents.train.checkpoint import CheckpointError, read_checkpoint, save_state

MODEL_NAME = "brake_net"


def save_brake_net(path: str | os.PathLike, net: BrakeNet, threshold: float, info: dict[str, Any]) -> None:
    """Write ``net`` (half-precision weights: the trunk alone is 4.4 MB so) with its ``threshold``."""
    state = {k: (v.half() if v.is_floating_point() else v).detach().cpu().clone() for k, v in net.state_dict().items()}
    save_state(path, MODEL_NAME, as_dict(net.config), state, {"threshold": float(threshold), **info})


def load_brake_net(path: str | os.PathLike) -> tuple[BrakeNet, float, dict[str, Any]]:
    """(the network in eval mode, float32; its threshold; the checkpoint's training record)."""
    doc = read_checkpoint(path)
    if doc["model"]["name"] != MODEL_NAME:
        raise CheckpointError(f"{path} holds a {doc['model']['name']!r} model, not a brake watch ({MODEL_NAME!r})")
    cfg = from_dict(BrakeNetConfig, doc["model"]["config"], what=f"{path} model config")
    net = BrakeNet(cfg)
    try:
        net.load_state_dict({k: v.float() if v.is_floating_point() else v for k, v in doc["state_dict"].items()})
    except RuntimeError as e:
        raise CheckpointError(f"{path}: weights do not fit the brake watch: {e}") from e
    net.eval()
    train = dict(doc.get("train", {}))
    return net, float(train.get("threshold", 0.5)), train
