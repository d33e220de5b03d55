"""CILRS: image + measured speed -> steer, throttle, brake, one head per command, plus a speed
prediction from the image features (the regulariser of Codevilla et al. 2019). The perception
backbone is VTGNet's MobileNet-V2 frame encoder, for a fair comparison, as the paper does."""

from __future__ import annotations

from typing import NamedTuple

import torch
from torch import nn

from agents.cilrs.config import CILRSConfig
from agents.nn.frame_encoder import FrameEncoder
from agents.nn.normalizer import ImageStandardizer, Standardizer
from agents.trajectory.spec import COMMANDS


class ControlOutput(NamedTuple):
    """``action`` [B,3]: steer in [-1,1], throttle and brake in [0,1] of the commanded branch;
    ``speed`` [B]: predicted current speed [m/s]; ``speed_std_units`` [B]: the same, standardised."""

    action: torch.Tensor
    speed: torch.Tensor
    speed_std_units: torch.Tensor


def _mlp(widths: list[int]) -> nn.Sequential:
    layers: list[nn.Module] = []
    for a, b in zip(widths[:-2], widths[1:-1]):
        layers += [nn.Linear(a, b), nn.ReLU(inplace=True)]
    layers.append(nn.Linear(widths[-2], widths[-1]))
    return nn.Sequential(*layers)


class CILRS(nn.Module):
    """``model(images[B,3,H,W], speed[B] m/s, command[B]) -> ControlOutput``."""

    def __init__(self, cfg: CILRSConfig | None = None):
        super().__init__()
        cfg = cfg or CILRSConfig()
        self.config = cfg
        self.image_norm = ImageStandardizer()
        self.speed_norm = Standardizer(1)
        self.encoder = FrameEncoder(cfg)
        self.measurement = nn.Sequential(nn.Linear(1, cfg.speed_dim), nn.ReLU(inplace=True),
                                         nn.Linear(cfg.speed_dim, cfg.speed_dim), nn.ReLU(inplace=True))
        self.join = nn.Sequential(nn.Linear(cfg.feature_dim + cfg.speed_dim, cfg.join_dim), nn.ReLU(inplace=True))
        h = cfg.branch_hidden
        self.branches = nn.ModuleList(_mlp([cfg.join_dim, h, h, 3]) for _ in COMMANDS)
        s = cfg.speed_head_hidden
        self.speed_head = _mlp([cfg.feature_dim, s, s, 1])

    def forward(self, images: torch.Tensor, speed: torch.Tensor, command: torch.Tensor) -> ControlOutput:  # noqa: D102
        command = torch.as_tensor(command, device=images.device).long().view(-1)
        if command.numel() and (int(command.min()) < 0 or int(command.max()) >= len(COMMANDS)):
            raise ValueError(f"command ids must be in 0..{len(COMMANDS) - 1} {COMMANDS}")
        features = self.encoder(self.image_norm(images))
        speed_in = self.speed_norm(speed.to(features.dtype).view(-1, 1))
        joined = self.join(torch.cat([features, self.measurement(speed_in)], dim=1))
        raw = torch.stack([branch(joined) for branch in self.branches], dim=1)      # [B, 3 branches, 3]
        raw = raw[torch.arange(raw.shape[0], device=raw.device), command]            # the commanded one
        action = torch.cat([torch.tanh(raw[:, :1]), torch.sigmoid(raw[:, 1:])], dim=1)
        speed_std = self.speed_head(features).squeeze(1)
        speed_pred = speed_std * self.speed_norm.std[0] + self.speed_norm.mean[0]
        return ControlOutput(action, speed_pred, speed_std)
