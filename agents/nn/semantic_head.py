"""A dense auxiliary head: the semantic class of every cell of the frame encoder's stride-8 map.

It reads the trunk's last map (stride 32, what the global pool sees) and its stride-8 map (detail the
last map has pooled away), like a one-level feature pyramid: the last map, projected and upsampled,
is added to the projected stride-8 map, then a 3x3 conv and a 1x1 classifier. Its loss back-propagates
into the whole trunk, so the features the planner pools must also say where walkers and vehicles are.

    logits = head(final_map, tap_map)    # [N, classes, H/8, W/8]
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn


class SemanticHead(nn.Module):
    """(final map [N,C32,h32,w32], stride-8 map [N,C8,h8,w8]) -> class logits [N,classes,h8,w8]."""

    def __init__(self, final_channels: int, tap_channels: int, classes: int, hidden: int = 64):
        super().__init__()
        self.deep = nn.Sequential(nn.Conv2d(final_channels, hidden, 1, bias=False), nn.BatchNorm2d(hidden))
        self.shallow = nn.Sequential(nn.Conv2d(tap_channels, hidden, 1, bias=False), nn.BatchNorm2d(hidden))
        self.mix = nn.Sequential(nn.ReLU(inplace=True), nn.Conv2d(hidden, hidden, 3, padding=1, bias=False),
                                 nn.BatchNorm2d(hidden), nn.ReLU(inplace=True), nn.Conv2d(hidden, classes, 1))

    def forward(self, final: torch.Tensor, tap: torch.Tensor) -> torch.Tensor:  # noqa: D102
        deep = F.interpolate(self.deep(final), size=tap.shape[-2:], mode="bilinear", align_corners=False)
        return self.mix(deep + self.shallow(tap))


def semantic_loss(logits: torch.Tensor, target: torch.Tensor, weight: torch.Tensor) -> torch.Tensor:
    """Class-weighted cross entropy of ``logits`` [N,K,h,w] against ``target`` [N,h,w] class ids,
    normalised by the weights of the targets (the weighted mean over cells)."""
    if logits.shape[-2:] != target.shape[-2:]:
        raise ValueError(f"semantic targets {tuple(target.shape[-2:])} do not match the head's grid "
                         f"{tuple(logits.shape[-2:])}: the labels were pooled for another input size")
    return F.cross_entropy(logits.float(), target.long(), weight=weight.to(logits.device))
