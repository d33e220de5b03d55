"""The per-image feature extractor F_i of VTGNet: MobileNet-V2 -> global average -> dropout -> FC.

This follows the authors' released model (``FeatExtractor``): the 1280-channel MobileNet-V2 map is
averaged over space, then ``Dropout(0.2)`` and ``Linear(1280, 512)``. The two halves are separate
methods so shared-frame training can run the trunk once per distinct frame (``pooled``) and apply the
dropout and projection per window (``project``), which keeps dropout masks independent per window.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import nn

from agents.nn.mobilenet_v2 import MobileNetV2
from vtg_gym.strict import finite


@dataclass
class FrameEncoderConfig:
    """Image size and width of the MobileNet-V2 frame encoder shared by every agent."""

    input_height: int = 88
    """Network input height [px]; frames are resized to it on loading (paper: 224)."""
    input_width: int = 200
    """Network input width [px] (paper: 224)."""
    width_mult: float = 0.5
    """MobileNet-V2 width multiplier: channels of every layer scale by it (paper: 1.0)."""
    feature_dim: int = 512
    """Length of the per-frame feature vector f_i."""
    feature_dropout: float = 0.2
    """Dropout before the per-frame projection (the authors' model: 0.2)."""

    def __post_init__(self) -> None:
        if self.input_height < 16 or self.input_width < 16:
            raise ValueError(f"input size must be at least 16x16 px, got {self.input_height}x{self.input_width}")
        finite(self.width_mult, "width_mult", above=0.0)
        if not 0.0 <= self.feature_dropout < 1.0:
            raise ValueError(f"feature_dropout must be in [0, 1), got {self.feature_dropout}")
        if self.feature_dim < 1:
            raise ValueError(f"feature_dim must be positive, got {self.feature_dim}")


class FrameEncoder(nn.Module):
    """Normalised image [N,3,H,W] -> feature [N, feature_dim].

    ``fast_cpu`` (a run-time switch, not part of the weights) runs the trunk under bfloat16 autocast
    in channels-last layout, which this kind of CPU (AVX-512, AMX) runs 1.2-1.7x faster than float32
    (``experiments/bench_training.py``); the pooled features come back as float32.
    """

    def __init__(self, cfg: FrameEncoderConfig):
        super().__init__()
        self.trunk = MobileNetV2(cfg.width_mult)
        self.dropout = nn.Dropout(cfg.feature_dropout)
        self.fc = nn.Linear(self.trunk.last_channel, cfg.feature_dim)
        self.fast_cpu = False

    def set_fast_cpu(self, enabled: bool) -> None:
        """bfloat16 autocast and channels-last for the trunk (see the class docstring)."""
        self.fast_cpu = bool(enabled)
        self.trunk.to(memory_format=torch.channels_last if enabled else torch.contiguous_format)

    @property
    def pooled_dim(self) -> int:
        return self.trunk.last_channel

    def pooled(self, images: torch.Tensor, frame_weight: torch.Tensor | None = None) -> torch.Tensor:
        """Trunk + global average pool: [N, pooled_dim]. ``frame_weight`` counts repeated frames."""
        if not self.fast_cpu:
            return self.trunk.pool(images, frame_weight)
        with torch.autocast("cpu", dtype=torch.bfloat16):
            out = self.trunk.pool(images.contiguous(memory_format=torch.channels_last), frame_weight)
        return out.float()

    def maps(self, images: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(pooled [N, pooled_dim], the trunk's last map, its stride-8 map), float32: for a dense head
        beside the pooled features (``MobileNetV2.forward_tapped``)."""
        if not self.fast_cpu:
            final, tap = self.trunk.forward_tapped(images)
        else:
            with torch.autocast("cpu", dtype=torch.bfloat16):
                final, tap = self.trunk.forward_tapped(images.contiguous(memory_format=torch.channels_last))
            final, tap = final.float(), tap.float()
        return final.mean(dim=(2, 3)), final, tap

    def project(self, pooled: torch.Tensor) -> torch.Tensor:
        """Dropout + FC on pooled features of any leading shape: [..., pooled_dim] -> [..., feature_dim]."""
        return self.fc(self.dropout(pooled))

    def forward(self, images: torch.Tensor) -> torch.Tensor:  # noqa: D102
        return self.project(self.pooled(images))
