"""Where training runs: ``--device auto|cpu|cuda`` and ``--amp``.

Batches are built on the CPU (from memory-mapped episodes and the frozen-trunk caches) and moved to
the device per step (:func:`to_device`); the model and the optimiser live there. Checkpoints are
written on the CPU (``save_checkpoint`` moves the weights), so a run trained on a GPU resumes, is
released and drives on a CPU machine. The batch order and history dropout are drawn on the CPU, so
they are the same on every device; dropout inside the model draws from the device's generator.
Nothing here is process-wide state: one process per device (DDP's layout) takes the same code.
"""

from __future__ import annotations

import contextlib
import dataclasses
from typing import Any, TypeVar

import torch

DEVICES = ("auto", "cpu", "cuda")
B = TypeVar("B")


def resolve_device(name: str) -> torch.device:
    """``auto``: CUDA when this torch sees a GPU, else the CPU; ``cuda`` without one is an error."""
    if name not in DEVICES:
        raise ValueError(f"unknown --device {name!r}; valid choices are {list(DEVICES)}")
    if name == "cuda" and not torch.cuda.is_available():
        raise ValueError("--device cuda: this torch sees no CUDA GPU (a CPU build, or no driver); "
                         "use --device cpu or auto")
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(name)


def to_device(batch: B, device: torch.device) -> B:
    """A copy of the dataclass ``batch`` with each tensor field on ``device`` (the same object on the CPU)."""
    if device.type == "cpu":
        return batch
    moved = {f.name: getattr(batch, f.name).to(device, non_blocking=True) for f in dataclasses.fields(batch)
             if isinstance(getattr(batch, f.name), torch.Tensor)}
    return dataclasses.replace(batch, **moved)


def autocast(device: torch.device, amp: bool) -> Any:
    """bfloat16 autocast on CUDA with ``amp`` (no loss scaling needed for bf16), else a no-op context."""
    if amp and device.type == "cuda":
        return torch.autocast("cuda", dtype=torch.bfloat16)
    return contextlib.nullcontext()
