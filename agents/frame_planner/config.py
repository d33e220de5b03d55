"""Configuration of the frame planner (one frame, the speed and the command -> the expert's plan)."""

from __future__ import annotations

from dataclasses import dataclass

from agents.nn.frame_encoder import FrameEncoderConfig


@dataclass
class FramePlannerConfig(FrameEncoderConfig):
    """Frame planner sizes: VTGNet's frame encoder, a speed input and one plan head per command."""

    speed_dim: int = 64
    """Width of the measured-speed input layer (speed 1 -> speed_dim)."""
    head_hidden: int = 256
    """Hidden width of each command's plan head and of the lane-pose head."""
    lane_weight: float = 0.2
    """Weight of the lane-pose loss (lane offset and heading error, read from the image alone) beside
    the plan loss (both on standardised values)."""
    semantic_weight: float = 0.0
    """Weight of an auxiliary semantic loss (0 = no semantic head): a dense head on the trunk
    (agents/nn/semantic_head.py) predicts the class of every stride-8 cell (road, sidewalk, object,
    sky, vehicle, pedestrian...; vtg_gym.render.labels), class-weighted cross entropy beside the plan
    loss. Needs data recorded with `python -m vtg_gym.collect --semantic`."""
    semantic_hidden: int = 64
    """Channels of the semantic head's convolutions."""

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.speed_dim < 1 or self.head_hidden < 1:
            raise ValueError(f"speed_dim and head_hidden must be positive, got {self.speed_dim}, {self.head_hidden}")
        if self.lane_weight < 0 or self.semantic_weight < 0:
            raise ValueError(f"lane_weight and semantic_weight must be >= 0, got {self.lane_weight}, "
                             f"{self.semantic_weight}")
        if self.semantic_hidden < 1:
            raise ValueError(f"semantic_hidden must be positive, got {self.semantic_hidden}")
