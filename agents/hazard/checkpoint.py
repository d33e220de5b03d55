"""Hazard-network checkpoints: ``agents.train``'s verified file format (weights-only loading, a digest),
under the model name ``hazard_net``."""

from __future__ import annotations

import os
from typing import Any

from agents.dataclass_cli import as_dict, from_dict
from agents.hazard.model import HazardNet, HazardNetConfig
from agents.train.checkpoint import CheckpointError, read_checkpoint, save_state

MODEL_NAME = "hazard_net"


def save_hazard_net(path: str | os.PathLike, net: HazardNet, info: dict[str, Any]) -> None:
    """Write ``net`` with half-precision weights (batch-norm counters stay integers)."""
    state = {k: (v.half() if v.is_floating_point() else v).detach().cpu().clone() for k, v in net.state_dict().items()}
    save_state(path, MODEL_NAME, as_dict(net.config), state, info)


def load_hazard_net(path: str | os.PathLike) -> tuple[HazardNet, dict[str, Any]]:
    """(the network in eval mode, float32; the checkpoint's training record)."""
    doc = read_checkpoint(path)
    if doc["model"]["name"] != MODEL_NAME:
        raise CheckpointError(f"{path} holds a {doc['model']['name']!r} model, not a hazard network ({MODEL_NAME!r})")
    net = HazardNet(from_dict(HazardNetConfig, doc["model"]["config"], what=f"{path} model config"))
    try:
        net.load_state_dict({k: v.float() if v.is_floating_point() else v for k, v in doc["state_dict"].items()})
    except RuntimeError as e:
        raise CheckpointError(f"{path}: weights do not fit the hazard network: {e}") from e
    return net.eval(), dict(doc.get("train", {}))
