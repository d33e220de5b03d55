"""The hazard watch's network: a small encoder-decoder that labels each 2x2 cell of the camera image.

Trained from scratch on the simulator's semantic labels (``vtg_gym.render.labels``), reduced to three
classes: a road user's pixels are what the watch must find, everything else is background. Three
stride-2 stages (to 1/8, with dilated convolutions for context) and two decoder stages back to 1/2
with skip connections, about 0.1 M weights and 0.13 G multiply-adds a frame at 88x200:

    net = HazardNet(HazardNetConfig())
    logits = net(frames)        # uint8 [N,3,88,200] -> [N,3,44,100]: background, pedestrian, vehicle
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from vtg_gym.render.labels import PEDESTRIAN, VEHICLE

#: The watch's classes, by id.
CLASSES: tuple[str, ...] = ("background", "pedestrian", "vehicle")
#: Class id of each ``vtg_gym.render.labels`` class id (road users keep theirs, the rest is background).
_FROM_SEMANTIC = np.zeros(256, np.uint8)
_FROM_SEMANTIC[PEDESTRIAN], _FROM_SEMANTIC[VEHICLE] = CLASSES.index("pedestrian"), CLASSES.index("vehicle")


def hazard_classes(semantic: np.ndarray) -> np.ndarray:
    """uint8 ``vtg_gym.render.labels`` class ids (any shape) -> the watch's class ids (``CLASSES``)."""
    return _FROM_SEMANTIC[np.asarray(semantic, np.uint8)]


@dataclass
class HazardNetConfig:
    """The hazard network's input and widths."""

    input_height: int = 88
    """Network input height [px] (the camera's own 88)."""
    input_width: int = 200
    """Network input width [px] (the camera's own 200)."""
    channels: tuple[int, int, int] = (16, 32, 64)
    """Channels at 1/2, 1/4 and 1/8 of the input size."""

    def __post_init__(self) -> None:
        if self.input_height < 16 or self.input_width < 16:
            raise ValueError(f"input size must be at least 16x16 px, got {self.input_height}x{self.input_width}")
        self.channels = tuple(int(c) for c in self.channels)
        if len(self.channels) != 3 or min(self.channels) < 1:
            raise ValueError(f"channels are three widths >= 1 (at 1/2, 1/4, 1/8), got {self.channels}")

    @property
    def grid(self) -> tuple[int, int]:
        """(h, w) of the output: the input size over 2, rounded up."""
        return -(-self.input_height // 2), -(-self.input_width // 2)


def _conv(cin: int, cout: int, stride: int = 1, dilation: int = 1) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(cin, cout, 3, stride, padding=dilation, dilation=dilation, bias=False),
                         nn.BatchNorm2d(cout), nn.ReLU(inplace=True))


class HazardNet(nn.Module):
    """uint8 frames [N,3,H,W] -> class logits [N,len(CLASSES),H/2,W/2] (``forward``);
    ``probabilities`` gives their softmax."""

    def __init__(self, cfg: HazardNetConfig | None = None):
        super().__init__()
        cfg = cfg or HazardNetConfig()
        self.config = cfg
        c1, c2, c3 = cfg.channels
        self.enc1 = nn.Sequential(_conv(3, c1, 2), _conv(c1, c1))
        self.enc2 = nn.Sequential(_conv(c1, c2, 2), _conv(c2, c2))
        self.enc3 = nn.Sequential(_conv(c2, c3, 2), _conv(c3, c3), _conv(c3, c3, dilation=2), _conv(c3, c3, dilation=4))
        self.dec2 = _conv(c3 + c2, c2)
        self.dec1 = _conv(c2 + c1, c1)
        self.out = nn.Conv2d(c1, len(CLASSES), 1)

    def forward(self, frames: torch.Tensor) -> torch.Tensor:  # noqa: D102
        if tuple(frames.shape[2:]) != (self.config.input_height, self.config.input_width):
            raise ValueError(f"frames must be {self.config.input_height}x{self.config.input_width}, "
                             f"got {tuple(frames.shape[2:])}")
        x = frames.float().div(255.0).sub(0.5).div(0.25) if frames.dtype == torch.uint8 else frames
        e1 = self.enc1(x)
        e2 = self.enc2(e1)
        e3 = self.enc3(e2)
        d2 = self.dec2(torch.cat([F.interpolate(e3, size=e2.shape[-2:], mode="bilinear", align_corners=False), e2], 1))
        d1 = self.dec1(torch.cat([F.interpolate(d2, size=e1.shape[-2:], mode="bilinear", align_corners=False), e1], 1))
        return self.out(d1)

    @torch.no_grad()
    def probabilities(self, frames: torch.Tensor) -> torch.Tensor:
        """Class probabilities [N,len(CLASSES),h,w] (eval mode is the caller's)."""
        return torch.softmax(self.forward(frames), dim=1)
