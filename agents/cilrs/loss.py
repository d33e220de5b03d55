"""The CILRS training loss: weighted L1 on the actions plus L1 on the speed prediction."""

from __future__ import annotations

import torch

from agents.cilrs.config import CILRSConfig
from agents.cilrs.model import ControlOutput


def cilrs_loss(out: ControlOutput, action: torch.Tensor, speed_std_units: torch.Tensor, cfg: CILRSConfig) -> torch.Tensor:
    """(1 - w_s) * mean_b sum_j w_j |a_j - a'_j| + w_s * mean_b |s - s'| (speed standardised)."""
    weights = torch.tensor([cfg.steer_weight, cfg.throttle_weight, cfg.brake_weight],
                           dtype=out.action.dtype, device=out.action.device)
    action_l1 = ((out.action - action).abs() * weights).sum(dim=1).mean()
    speed_l1 = (out.speed_std_units - speed_std_units).abs().mean()
    return (1.0 - cfg.speed_loss_weight) * action_l1 + cfg.speed_loss_weight * speed_l1
