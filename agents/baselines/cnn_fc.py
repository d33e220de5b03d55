"""CNN-FC (after TCNN, Xu et al. 2017): the 12 frame features are concatenated and compressed by FC layers."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from agents.nn.frame_encoder import FrameEncoderConfig
from agents.trajectory.branched import BranchedTrajectoryModel
from agents.trajectory.layers import mlp
from agents.trajectory.output import TrajectoryOutput
from agents.trajectory.spec import FUTURE_POINTS, PAST_FRAMES, VALUES


@dataclass
class CnnFcConfig(FrameEncoderConfig):
    """CNN-FC sizes."""

    fc_widths: tuple[int, ...] = (1024, 512, 128)
    """Hidden widths of the FC layers from 12 x feature_dim to 22 x 3."""


class CnnFcGenerator(nn.Module):
    def __init__(self, cfg: CnnFcConfig):
        super().__init__()
        self.fc = mlp(cfg.feature_dim * PAST_FRAMES, cfg.fc_widths, FUTURE_POINTS * VALUES)

    def output_layers(self) -> list[nn.Linear]:
        """The last Linear of the head."""
        return [self.fc[-1]]

    def forward(self, image_features: torch.Tensor, motions: torch.Tensor) -> TrajectoryOutput:  # noqa: D102
        b = image_features.shape[0]
        out = self.fc(image_features.reshape(b, -1)).view(b, FUTURE_POINTS, VALUES)
        return TrajectoryOutput(out, None, None)


class CnnFc(BranchedTrajectoryModel):
    """Images only; ignores the motions."""

    def __init__(self, cfg: CnnFcConfig | None = None):
        cfg = cfg or CnnFcConfig()
        super().__init__(cfg, lambda: CnnFcGenerator(cfg))
        self.config = cfg
