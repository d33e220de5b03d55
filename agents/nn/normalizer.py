"""Input normalisation whose statistics live in the model's buffers, hence in every checkpoint."""

from __future__ import annotations

import torch
from torch import nn

#: ImageNet channel statistics (the authors' preprocessing), for use with ImageNet-pretrained weights.
IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


class Standardizer(nn.Module):
    """(x - mean) / std over the last axis, with ``mean`` and ``std`` saved as buffers."""

    def __init__(self, size: int):
        super().__init__()
        self.register_buffer("mean", torch.zeros(size))
        self.register_buffer("std", torch.ones(size))
        self.register_buffer("fitted", torch.zeros((), dtype=torch.bool))

    def set(self, mean, std) -> None:
        """Store statistics (a std below 1e-6 is raised to 1 so constant inputs stay finite)."""
        mean = torch.as_tensor(mean, dtype=self.mean.dtype).reshape(self.mean.shape)
        std = torch.as_tensor(std, dtype=self.std.dtype).reshape(self.std.shape)
        std = torch.where(std < 1e-6, torch.ones_like(std), std)
        self.mean.copy_(mean)
        self.std.copy_(std)
        self.fitted.fill_(True)

    def forward(self, x: torch.Tensor) -> torch.Tensor:  # noqa: D102
        return (x - self.mean) / self.std


class ImageStandardizer(Standardizer):
    """uint8 or [0,1] float images [..., 3, H, W] -> per-channel standardised float images."""

    def __init__(self):
        super().__init__(3)

    def forward(self, images: torch.Tensor) -> torch.Tensor:  # noqa: D102
        x = images.float().div_(255.0) if images.dtype == torch.uint8 else images
        x = x.to(self.mean.dtype)
        return (x - self.mean[:, None, None]) / self.std[:, None, None]
