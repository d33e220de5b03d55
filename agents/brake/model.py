"""The brake watch's network: a frozen MobileNet-V2 trunk and a small head on two of its feature maps.

The trunk is a trained frame encoder's (the released frame planner's by default, the one the released
VTGNet's branches share), kept fixed: the head learns from its final map, [1280, H/32, W/32], which
keeps where in the image a feature lies (a walker at the kerb, a vehicle ahead) where VTGNet's
per-frame vector averages it away. Two maps go in, the current frame's and the one ``lag_steps``
control steps before (what moved), with the speed and the command:

    net = BrakeNet(BrakeNetConfig())
    maps = net.maps(frames)                          # uint8 [N,3,H,W] -> [N,1280,h,w]
    logit = net.head(maps_now, maps_before, speed, command)   # [B]: log-odds of "brake hard now"
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from agents.nn.frame_encoder import FrameEncoder
from agents.nn.mobilenet_v2 import MobileNetV2
from agents.nn.normalizer import ImageStandardizer
from agents.trajectory.spec import COMMANDS

#: Speeds enter the head divided by this [m/s].
SPEED_SCALE_M_S = 10.0


@dataclass
class BrakeNetConfig:
    """The brake watch's network; the trunk's part must match the frame encoder it is taken from."""

    input_height: int = 64
    """Network input height [px] (the released models': 64)."""
    input_width: int = 144
    """Network input width [px] (the released models': 144)."""
    width_mult: float = 0.5
    """MobileNet-V2 width multiplier of the trunk (the released models': 0.5)."""
    lag_steps: int = 4
    """The second map is the frame this many control steps (1/15 s each) before the current one."""
    reduce_channels: int = 64
    """Channels each map is reduced to (a 1x1 convolution) before the two are joined."""
    hidden: int = 128
    """Width of the head's hidden layer."""
    dropout: float = 0.3
    """Dropout on the joined maps while training."""

    def __post_init__(self) -> None:
        if self.input_height < 32 or self.input_width < 32:
            raise ValueError(f"input size must be at least 32x32 px, got {self.input_height}x{self.input_width}")
        for name in ("lag_steps", "reduce_channels", "hidden"):
            if getattr(self, name) < 1:
                raise ValueError(f"{name} must be >= 1, got {getattr(self, name)}")
        if not 0.0 <= self.dropout < 1.0:
            raise ValueError(f"dropout must be in [0, 1), got {self.dropout}")

    @property
    def map_size(self) -> tuple[int, int]:
        """(h, w) of the trunk's final map: the input size over 32, rounded up."""
        return -(-self.input_height // 32), -(-self.input_width // 32)


class BrakeNet(nn.Module):
    """``maps(frames)`` runs the trunk; ``head(now, before, speed, command)`` the classifier."""

    def __init__(self, cfg: BrakeNetConfig | None = None):
        super().__init__()
        cfg = cfg or BrakeNetConfig()
        self.config = cfg
        self.image_norm = ImageStandardizer()
        self.trunk = MobileNetV2(cfg.width_mult)
        c, (h, w) = cfg.reduce_channels, cfg.map_size
        self.reduce = nn.Sequential(nn.Conv2d(self.trunk.last_channel, c, 1), nn.ReLU(inplace=True))
        self.mix = nn.Sequential(nn.Dropout(cfg.dropout), nn.Conv2d(2 * c, c, 3, padding=1), nn.ReLU(inplace=True))
        self.fc = nn.Sequential(nn.Linear(c * h * w + 1 + len(COMMANDS), cfg.hidden), nn.ReLU(inplace=True),
                                nn.Linear(cfg.hidden, 1))

    def take_trunk(self, source: nn.Module) -> None:
        """Load the MobileNet-V2 trunk and the image normalisation of a trained model's frame encoder
        (found as ``--init-trunk`` finds it: a frame planner, CILRS; VTGNet: its first branch's, the
        branches of the released one share it)."""
        encoders = [m for m in source.modules() if isinstance(m, FrameEncoder)]
        if not encoders:
            raise ValueError(f"{type(source).__name__} has no frame encoder to take a trunk from")
        try:
            self.trunk.load_state_dict(encoders[0].trunk.state_dict())
        except RuntimeError as e:
            raise ValueError(f"the frame encoder's trunk does not fit the brake watch's (width_mult "
                             f"{self.config.width_mult}): {e}") from e
        self.image_norm.set(source.image_norm.mean, source.image_norm.std)

    def freeze_trunk(self) -> None:
        """Keep the trunk (and the image normalisation) fixed: eval-mode batch norms, no gradients."""
        for p in self.trunk.parameters():
            p.requires_grad_(False)
        self.trunk.eval()

    def train(self, mode: bool = True) -> "BrakeNet":  # the trunk stays in eval mode
        super().train(mode)
        self.trunk.eval()
        return self

    @torch.no_grad()
    def maps(self, frames: torch.Tensor) -> torch.Tensor:
        """uint8 frames [N,3,H,W] at the input size -> the trunk's final maps [N,1280,h,w] (float32)."""
        if tuple(frames.shape[2:]) != (self.config.input_height, self.config.input_width):
            raise ValueError(f"frames must be {self.config.input_height}x{self.config.input_width}, "
                             f"got {tuple(frames.shape[2:])}")
        return self.trunk(self.image_norm(frames))

    def head(self, now: torch.Tensor, before: torch.Tensor, speed: torch.Tensor, command: torch.Tensor) -> torch.Tensor:
        """Maps [B,1280,h,w] of the current and the earlier frame, speed [B] m/s, command ids [B] ->
        logits [B] of "brake hard now"."""
        command = torch.as_tensor(command).long().view(-1)
        if command.numel() and (int(command.min()) < 0 or int(command.max()) >= len(COMMANDS)):
            raise ValueError(f"command ids must be in 0..{len(COMMANDS) - 1} {COMMANDS}")
        x = self.mix(torch.cat([self.reduce(now.float()), self.reduce(before.float())], dim=1)).flatten(1)
        extra = [speed.float().view(-1, 1) / SPEED_SCALE_M_S, F.one_hot(command, len(COMMANDS)).float()]
        return self.fc(torch.cat([x, *extra], dim=1)).squeeze(1)
