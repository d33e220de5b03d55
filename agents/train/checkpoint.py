"""Checkpoints: the weights, the config that rebuilds the model, and the training state to resume.

A checkpoint is a plain dict of tensors, numbers, strings and lists, so it loads with
``torch.load(..., weights_only=True)`` (no code runs on loading). It carries::

    format, version          what this file is ("vtg_gym.agents.checkpoint", 1)
    model                    {"name": registry name, "config": the model config as a dict}
    state_dict               the model's weights and buffers (normalisation statistics included)
    digest                   sha256 over name, config and every state_dict tensor
    train                    optimiser state, epoch / step position, early-stopping state, history, RNG

Loading checks each of these and raises ``CheckpointError`` with what is wrong: not a torch file,
truncated, not ours (a bare state dict, say), an unknown model, a config with unknown keys, changed
weights (digest mismatch), missing or unexpected tensors. Files are written atomically.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any

import torch
from torch import nn

from agents import registry
from agents.dataclass_cli import as_dict, from_dict
from vtg_gym.atomic import atomic_open

FORMAT = "vtg_gym.agents.checkpoint"
VERSION = 1


class CheckpointError(RuntimeError):
    """A checkpoint file that cannot be loaded, and why."""


def state_digest(name: str, config: dict[str, Any], state_dict: dict[str, torch.Tensor]) -> str:
    h = hashlib.sha256()
    h.update(json.dumps({"name": name, "config": config}, sort_keys=True).encode())
    for key in sorted(state_dict):
        t = state_dict[key].detach().cpu().contiguous()
        h.update(key.encode())
        h.update(f"{t.dtype}{tuple(t.shape)}".encode())
        h.update(t.reshape(-1).view(torch.uint8).numpy().tobytes() if t.numel() else b"")
    return h.hexdigest()


def save_checkpoint(path: str | os.PathLike, model_name: str, model_config: Any, model: nn.Module,
                    train_state: dict[str, Any] | None = None) -> Path:
    """Write ``path`` atomically (temporary file, fsync, rename)."""
    state = {k: v.detach().cpu() for k, v in model.state_dict().items()}
    return save_state(path, model_name, as_dict(model_config), state, train_state)


def save_state(path: str | os.PathLike, model_name: str, config: dict[str, Any], state: dict[str, torch.Tensor],
               train_state: dict[str, Any] | None = None) -> Path:
    """Write a checkpoint of a state dict (``config`` as a plain dict), with its digest, atomically."""
    doc = {
        "format": FORMAT, "version": VERSION,
        "model": {"name": model_name, "config": config},
        "state_dict": state,
        "digest": state_digest(model_name, config, state),
        "train": train_state or {},
    }
    return atomic_save(doc, Path(path))


def atomic_save(doc: dict[str, Any], path: Path) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_open(path, "wb") as f:
        torch.save(doc, f)
    return path


def read_checkpoint(path: str | os.PathLike) -> dict[str, Any]:
    """Load and verify a checkpoint dict (weights_only); raises ``CheckpointError``."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"no checkpoint at {path}")
    try:
        doc = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # noqa: BLE001 - truncated, corrupted or unsafe pickles all land here
        raise CheckpointError(f"{path} is not a loadable checkpoint (corrupted, truncated, or it holds "
                              f"objects that weights_only loading refuses): {e}") from e
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        kind = type(doc).__name__
        hint = " (it looks like a bare state dict)" if isinstance(doc, dict) and "format" not in doc else ""
        raise CheckpointError(f"{path} is not a {FORMAT} file: got a {kind} without the format marker{hint}")
    if doc.get("version", 0) > VERSION:
        raise CheckpointError(f"{path} has checkpoint version {doc.get('version')}; this code reads <= {VERSION}")
    for key in ("model", "state_dict", "digest"):
        if key not in doc:
            raise CheckpointError(f"{path} lacks its {key!r} entry")
    model = doc["model"]
    if not isinstance(model, dict) or "name" not in model or "config" not in model:
        raise CheckpointError(f"{path}: malformed 'model' entry {model!r}")
    digest = state_digest(model["name"], model["config"], doc["state_dict"])
    if digest != doc["digest"]:
        raise CheckpointError(f"{path} has been modified: its weights or config do not match its digest")
    return doc


def model_from_checkpoint(doc: dict[str, Any], path: str | os.PathLike = "checkpoint") -> tuple[nn.Module, Any]:
    """Rebuild the model of a verified checkpoint dict and load its weights; returns (model, config)."""
    name = doc["model"]["name"]
    try:
        spec = registry.get(name)
    except registry.UnknownModelError as e:
        raise CheckpointError(f"{path}: {e}") from e
    try:
        cfg = from_dict(spec.config_cls, doc["model"]["config"], what=f"{path} model config")
    except (ValueError, TypeError) as e:
        raise CheckpointError(str(e)) from e
    model = spec.make(cfg)
    missing, unexpected = _key_diff(model.state_dict(), doc["state_dict"])
    if missing or unexpected:
        raise CheckpointError(f"{path}: weights do not fit model {name!r}: missing {missing[:5]}, "
                              f"unexpected {unexpected[:5]}")
    try:
        model.load_state_dict(doc["state_dict"])
    except RuntimeError as e:
        raise CheckpointError(f"{path}: weights do not fit model {name!r}: {e}") from e
    return model, cfg


def load_model(path: str | os.PathLike) -> tuple[nn.Module, dict[str, Any]]:
    """Model (in eval mode) and the checkpoint dict from ``path``."""
    doc = read_checkpoint(path)
    model, _ = model_from_checkpoint(doc, path)
    model.eval()
    return model, doc


def _key_diff(own: dict[str, Any], theirs: dict[str, Any]) -> tuple[list[str], list[str]]:
    return sorted(set(own) - set(theirs)), sorted(set(theirs) - set(own))
