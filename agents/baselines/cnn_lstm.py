"""CNN-LSTM (after Xu et al. 2017): frame features -> 3-layer LSTM (512) -> FC layers."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from agents.nn.frame_encoder import FrameEncoderConfig
from agents.trajectory.branched import BranchedTrajectoryModel
from agents.trajectory.layers import mlp
from agents.trajectory.output import TrajectoryOutput
from agents.trajectory.spec import FUTURE_POINTS, VALUES


@dataclass
class CnnLstmConfig(FrameEncoderConfig):
    """CNN-LSTM sizes."""

    lstm_hidden: int = 512
    """Hidden size of the LSTM (the paper: a vector in R^512)."""
    lstm_layers: int = 3
    """Number of stacked LSTM layers."""
    head_hidden: int = 128
    """Hidden width of the FC head to 22 x 3."""


class CnnLstmGenerator(nn.Module):
    def __init__(self, cfg: CnnLstmConfig):
        super().__init__()
        self.lstm = nn.LSTM(cfg.feature_dim, cfg.lstm_hidden, num_layers=cfg.lstm_layers, batch_first=True)
        self.head = mlp(cfg.lstm_hidden, (cfg.head_hidden,), FUTURE_POINTS * VALUES)

    def output_layers(self) -> list[nn.Linear]:
        """The last Linear of the head."""
        return [self.head[-1]]

    def forward(self, image_features: torch.Tensor, motions: torch.Tensor) -> TrajectoryOutput:  # noqa: D102
        hidden, _ = self.lstm(image_features)
        out = self.head(hidden[:, -1]).view(-1, FUTURE_POINTS, VALUES)
        return TrajectoryOutput(out, None, None)


class CnnLstm(BranchedTrajectoryModel):
    """Images only; ignores the motions."""

    def __init__(self, cfg: CnnLstmConfig | None = None):
        cfg = cfg or CnnLstmConfig()
        super().__init__(cfg, lambda: CnnLstmGenerator(cfg))
        self.config = cfg
