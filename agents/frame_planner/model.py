"""The frame planner: what one camera frame, the speed and the command say about the next 3 s.

It predicts the expert's plan (22 points of x, y, v in the body frame, as VTGNet) from a single frame
with one head per command, and the ego's pose in its lane (lane offset, heading error) from the image
alone. Every frame of every command trains its one shared ``FrameEncoder``, where VTGNet's three
branches would each see only their command's frames (turns are rare), so it is how the frame
encoders start (``python -m agents.train --model vtgnet --init-encoder FRAME_PLANNER.pt``): the
paper's VTGNet started from ImageNet and RobotCar weights, which cannot be downloaded here.

With ``semantic_weight > 0`` a dense head also predicts the semantic class of every stride-8 cell of
the image (``agents/nn/semantic_head.py``), an auxiliary target that teaches the shared encoder where
the walkers and vehicles are.

    model(images[B,3,H,W], speed[B] m/s, command[B]) -> FramePlan
"""

from __future__ import annotations

from typing import NamedTuple

import torch
from torch import nn

from agents.frame_planner.config import FramePlannerConfig
from agents.nn.frame_encoder import FrameEncoder
from agents.data.semantic import NUM_CLASSES
from agents.nn.normalizer import ImageStandardizer, Standardizer
from agents.nn.semantic_head import SemanticHead, semantic_loss
from agents.trajectory.layers import mlp
from agents.trajectory.spec import COMMANDS, FUTURE_POINTS, VALUES

LANE_VALUES = 2  # lane offset [m], heading error [rad]


class FramePlan(NamedTuple):
    """``trajectory`` [B,22,3] in m and m/s; ``trajectory_std`` [B,66] and ``lane_std`` [B,2] in
    standardised units (what the loss compares); ``lane`` [B,2]: lane offset [m], heading error [rad];
    ``semantic`` [B,classes,H/8,W/8]: class logits of the semantic head (None without one)."""

    trajectory: torch.Tensor
    trajectory_std: torch.Tensor
    lane: torch.Tensor
    lane_std: torch.Tensor
    semantic: torch.Tensor | None = None


class FramePlanner(nn.Module):
    """One frame encoder, a speed layer, a plan head per command and a lane-pose head."""

    def __init__(self, cfg: FramePlannerConfig | None = None):
        super().__init__()
        cfg = cfg or FramePlannerConfig()
        self.config = cfg
        out = FUTURE_POINTS * VALUES
        self.image_norm = ImageStandardizer()
        self.speed_norm = Standardizer(1)
        self.output_scale = Standardizer(out)
        self.lane_scale = Standardizer(LANE_VALUES)
        self.encoder = FrameEncoder(cfg)
        self.speed = nn.Sequential(nn.Linear(1, cfg.speed_dim), nn.ReLU(inplace=True))
        self.heads = nn.ModuleList(mlp(cfg.feature_dim + cfg.speed_dim, (cfg.head_hidden,), out) for _ in COMMANDS)
        self.lane_head = mlp(cfg.feature_dim, (cfg.head_hidden,), LANE_VALUES)
        self.semantic_head = None
        if cfg.semantic_weight > 0:
            trunk = self.encoder.trunk
            self.semantic_head = SemanticHead(trunk.last_channel, trunk.tap_channels, NUM_CLASSES, cfg.semantic_hidden)
            #: the semantic loss's weight per class, from the training labels (agents.data.semantic.class_weights)
            self.register_buffer("semantic_class_weight", torch.ones(NUM_CLASSES))

    def forward(self, images: torch.Tensor, speed: torch.Tensor, command: torch.Tensor) -> FramePlan:  # noqa: D102
        command = torch.as_tensor(command, device=images.device).long().view(-1)
        if command.numel() and (int(command.min()) < 0 or int(command.max()) >= len(COMMANDS)):
            raise ValueError(f"command ids must be in 0..{len(COMMANDS) - 1} {COMMANDS}")
        semantic = None
        if self.semantic_head is None:
            features = self.encoder(self.image_norm(images)).float()
        else:
            pooled, final, tap = self.encoder.maps(self.image_norm(images))
            features = self.encoder.project(pooled).float()
            semantic = self.semantic_head(final, tap)
        joined = torch.cat([features, self.speed(self.speed_norm(speed.float().view(-1, 1)))], dim=1)
        raw = torch.stack([head(joined) for head in self.heads], dim=1)           # [B, 3 commands, 66]
        plan_std = raw[torch.arange(raw.shape[0], device=raw.device), command]
        lane_std = self.lane_head(features)
        b = plan_std.shape[0]
        trajectory = (plan_std * self.output_scale.std + self.output_scale.mean).view(b, FUTURE_POINTS, VALUES)
        lane = lane_std * self.lane_scale.std + self.lane_scale.mean
        return FramePlan(trajectory, plan_std, lane, lane_std, semantic)


def frame_planner_loss(out: FramePlan, model: FramePlanner, plan: torch.Tensor, lane: torch.Tensor,
                       semantic: torch.Tensor | None = None) -> torch.Tensor:
    """Mean squared error on the standardised plan plus ``lane_weight`` times that on the lane pose,
    plus ``semantic_weight`` times the semantic head's cross entropy against ``semantic`` [B,H/8,W/8]
    (class ids; needed when the model has the head)."""
    plan_std = model.output_scale(plan.reshape(plan.shape[0], -1))
    lane_std = model.lane_scale(lane)
    cfg = model.config
    loss = (out.trajectory_std - plan_std).square().mean() + cfg.lane_weight * (out.lane_std - lane_std).square().mean()
    if out.semantic is not None:
        if semantic is None:
            raise ValueError("this frame planner has a semantic head (semantic_weight > 0) and the batch has no "
                             "semantic labels: record the data with python -m vtg_gym.collect --semantic")
        loss = loss + cfg.semantic_weight * semantic_loss(out.semantic, semantic, model.semantic_class_weight)
    return loss
