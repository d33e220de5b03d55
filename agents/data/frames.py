"""Camera frames at the network's input size, kept as uint8 [T,3,H,W] tensors (channels first)."""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F


def to_model_frames(images: np.ndarray, height: int, width: int, chunk: int = 256) -> torch.Tensor:
    """uint8 [T,h,w,3] -> uint8 [T,3,height,width]; resized (bilinear, antialiased) only if needed."""
    images = np.asarray(images)
    if images.ndim != 4 or images.shape[-1] != 3 or images.dtype != np.uint8:
        raise ValueError(f"images must be uint8 [T,H,W,3], got {images.dtype} {images.shape}")
    frames = torch.from_numpy(np.ascontiguousarray(images)).permute(0, 3, 1, 2)
    if frames.shape[2:] == (height, width):
        return frames.contiguous()
    out = torch.empty((frames.shape[0], 3, height, width), dtype=torch.uint8)
    for s in range(0, frames.shape[0], chunk):
        x = frames[s:s + chunk].float()
        y = F.interpolate(x, size=(height, width), mode="bilinear", align_corners=False, antialias=True)
        out[s:s + chunk] = y.round_().clamp_(0, 255).to(torch.uint8)
    return out
