"""Semantic labels (``python -m vtg_gym.collect --semantic``) on the grid a dense head predicts.

The collector records each camera image's per-pixel classes (``vtg_gym.render.labels``). A head on
the frame encoder's stride-8 map predicts one class per cell of that map, so the labels are pooled
onto it: each cell takes its most frequent class, except that a cell showing any pixel of a road
user (a pedestrian first, then a vehicle) takes that class, so a walker a few pixels wide at 25 m is
not averaged away. The pooled labels are cached beside the frames (``.cache/semantic_HxW``).
"""

from __future__ import annotations

import os
from collections.abc import Callable

import numpy as np
import torch
import torch.nn.functional as F

from agents.data.frames import as_tensor, cache_file, load_cached
from vtg_gym.render.labels import ROAD_USERS, SEMANTIC_CLASSES

NUM_CLASSES = len(SEMANTIC_CLASSES)


def semantic_grid(height: int, width: int) -> tuple[int, int]:
    """The stride-8 grid (h, w) of a MobileNet-V2 input of ``height`` x ``width`` px (each stride-2
    layer rounds up): 8x18 for 64x144, 11x25 for 88x200."""
    return -(-height // 8), -(-width // 8)


def pool_semantic(labels: np.ndarray, size: tuple[int, int], chunk: int = 64) -> np.ndarray:
    """uint8 labels [T,H,W] -> uint8 [T,h,w] on the ``size`` grid (any ratio: cells are areas of the
    image), road users kept (the module docstring). Raises ValueError on class ids out of range."""
    labels = np.asarray(labels)
    if labels.ndim != 3 or labels.dtype != np.uint8:
        raise ValueError(f"semantic labels must be uint8 [T,H,W], got {labels.dtype} {labels.shape}")
    if labels.size and int(labels.max()) >= NUM_CLASSES:
        raise ValueError(f"semantic class id {int(labels.max())} out of range: the classes are "
                         f"{list(SEMANTIC_CLASSES)}")
    out = np.empty((len(labels), *size), np.uint8)
    for s in range(0, len(labels), chunk):
        x = torch.from_numpy(labels[s:s + chunk]).long()
        onehot = F.one_hot(x, NUM_CLASSES).permute(0, 3, 1, 2).float()      # [t,K,H,W]
        cover = F.adaptive_avg_pool2d(onehot, size)                          # [t,K,h,w]: share of each class
        cls = cover.argmax(1)
        for klass in reversed(ROAD_USERS):  # the most important last, so it wins
            cls[cover[:, klass] > 0] = klass
        out[s:s + chunk] = cls.to(torch.uint8).numpy()
    return out


def cached_semantic(episode_file: str | os.PathLike, read_labels: Callable[[], np.ndarray],
                    size: tuple[int, int]) -> torch.Tensor:
    """``pool_semantic(read_labels(), size)`` as uint8 [T,h,w], through the episode's cache."""
    path = cache_file(episode_file, f"semantic_{size[0]}x{size[1]}")
    return as_tensor(load_cached(path, lambda: pool_semantic(read_labels(), size), mmap=True))


def class_weights(pooled: list[np.ndarray] | list[torch.Tensor], power: float = 0.5,
                  max_weight: float = 20.0, num_classes: int = NUM_CLASSES) -> torch.Tensor:
    """Loss weight [K] per class from the pooled training labels: ``share ** -power``, scaled so that
    the average cell weighs 1, at most ``max_weight`` (a class that never occurs gets ``max_weight``):
    rare classes (pedestrians are about 1% of the cells) count for more without drowning the rest.
    ``num_classes``: the number of class ids (``SEMANTIC_CLASSES``' by default)."""
    counts = torch.zeros(num_classes, dtype=torch.float64)
    for p in pooled:
        counts += torch.bincount(torch.as_tensor(np.asarray(p)).reshape(-1).long(), minlength=num_classes).double()
    if counts.sum() == 0:
        raise ValueError("no semantic labels to weigh the classes by")
    share = counts / counts.sum()
    w = torch.where(share > 0, share.clamp_min(1e-12) ** -power, torch.zeros_like(share))
    w = w / (share * w).sum()
    w = torch.where(share > 0, w.clamp(max=max_weight), torch.full_like(w, max_weight))
    return w.float()
