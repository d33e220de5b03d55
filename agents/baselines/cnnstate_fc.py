"""CNNState-FC (after the merging model of Eraqi et al.): per-step image and motion features are
concatenated and compressed by FC layers."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from agents.nn.frame_encoder import FrameEncoderConfig
from agents.trajectory.branched import BranchedTrajectoryModel
from agents.trajectory.layers import balance_module, mlp
from agents.trajectory.output import TrajectoryOutput
from agents.trajectory.spec import FUTURE_POINTS, PAST_FRAMES, VALUES


@dataclass
class CnnStateFcConfig(FrameEncoderConfig):
    """CNNState-FC sizes."""

    motion_dim: int = 128
    """Output width of the motion FC (the same balance module as VTGNet)."""
    fc_widths: tuple[int, ...] = (1024, 512, 128)
    """Hidden widths of the FC layers from 12 x (feature_dim + motion_dim) to 22 x 3."""


class CnnStateFcGenerator(nn.Module):
    def __init__(self, cfg: CnnStateFcConfig):
        super().__init__()
        self.balance = balance_module(cfg.motion_dim)
        self.fc = mlp((cfg.feature_dim + cfg.motion_dim) * PAST_FRAMES, cfg.fc_widths, FUTURE_POINTS * VALUES)

    def output_layers(self) -> list[nn.Linear]:
        """The last Linear of the head."""
        return [self.fc[-1]]

    def forward(self, image_features: torch.Tensor, motions: torch.Tensor) -> TrajectoryOutput:  # noqa: D102
        b = image_features.shape[0]
        packed = torch.cat([image_features, self.balance(motions)], dim=2).reshape(b, -1)
        return TrajectoryOutput(self.fc(packed).view(b, FUTURE_POINTS, VALUES), None, None)


class CnnStateFc(BranchedTrajectoryModel):
    """Images and motions."""

    def __init__(self, cfg: CnnStateFcConfig | None = None):
        cfg = cfg or CnnStateFcConfig()
        super().__init__(cfg, lambda: CnnStateFcGenerator(cfg))
        self.config = cfg
