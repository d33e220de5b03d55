"""Configuration of CILRS (Codevilla et al. 2019) with VTGNet's MobileNet-V2 frame encoder."""

from __future__ import annotations

from dataclasses import dataclass

from agents.nn.frame_encoder import FrameEncoderConfig


@dataclass
class CILRSConfig(FrameEncoderConfig):
    """CILRS sizes and loss weights (the loss weights are those of the CILRS release)."""

    speed_dim: int = 128
    """Width of the measured-speed module (speed 1 -> speed_dim -> speed_dim)."""
    join_dim: int = 512
    """Width of the join layer over <image features, speed features>."""
    branch_hidden: int = 256
    """Hidden width of each command branch (2 hidden layers -> steer, throttle, brake)."""
    speed_head_hidden: int = 256
    """Hidden width of the speed-prediction head (2 hidden layers -> speed), fed by the image features."""
    steer_weight: float = 0.5
    """L1 weight of steer in the action loss."""
    throttle_weight: float = 0.45
    """L1 weight of throttle in the action loss."""
    brake_weight: float = 0.05
    """L1 weight of brake in the action loss."""
    speed_loss_weight: float = 0.05
    """Weight of the speed-prediction L1 loss (on standardised speed); the action loss gets 1 minus it."""

    def __post_init__(self) -> None:
        super().__post_init__()
        if not 0.0 <= self.speed_loss_weight < 1.0:
            raise ValueError(f"speed_loss_weight must be in [0, 1), got {self.speed_loss_weight}")
