"""The output of a trajectory model."""

from __future__ import annotations

from typing import NamedTuple

import torch


class TrajectoryOutput(NamedTuple):
    """``trajectory`` [B,22,3]: future (x lateral right [m], y forward [m], v [m/s]) in the body frame at t;
    ``log_var`` [B,22,3]: predicted log variance of each output, or None for models without uncertainty;
    ``attention`` [B,12]: softmax weights over the 12 past steps (sum 1), or None without attention."""

    trajectory: torch.Tensor
    log_var: torch.Tensor | None
    attention: torch.Tensor | None
