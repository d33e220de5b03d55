"""Camera frames at the network's input size, kept as uint8 [T,3,H,W] tensors (channels first).

Decompressing and resizing an episode's images costs far more than reading them back at the input
size, so ``cached_model_frames`` keeps the resized frames in ``DATASET/.cache/frames_HxW/`` (one
``.npy`` per episode, named by the episode file's size and time, so a rewritten episode is not served
stale frames). The cache is only an optimisation: delete it freely; a read-only dataset is not cached.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch
import torch.nn.functional as F

from vtg_gym.atomic import atomic_open


def parse_size(text: str, what: str = "a size") -> tuple[int, int]:
    """'88x200' -> (88, 200): an image size HxW in pixels; anything else is an error naming the form."""
    try:
        h, w = (int(v) for v in str(text).lower().split("x"))
    except ValueError:
        raise ValueError(f"{what} is HxW in pixels, e.g. 88x200; got {text!r}") from None
    if h < 16 or w < 16:
        raise ValueError(f"{what} must be at least 16x16 pixels, got {text!r}")
    return h, w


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


def cache_file(episode_file: str | os.PathLike, kind: str) -> Path:
    """Where the cache ``kind`` (e.g. ``frames_64x144``) keeps what it derives from ``episode_file``."""
    path = Path(episode_file)
    st = path.stat()
    return path.parent.parent / ".cache" / kind / f"{path.stem}.{st.st_size}-{st.st_mtime_ns}.npy"


def load_cached(path: Path, make: Callable[[], np.ndarray], mmap: bool = False) -> np.ndarray:
    """The array cached at ``path``, or ``make()`` written there atomically (if the disk allows).
    ``mmap``: return the cache file memory-mapped read-only, so the OS pages it in and out as memory
    allows (a dataset larger than memory still trains)."""
    if path.is_file():
        try:
            return np.load(path, allow_pickle=False, mmap_mode="r" if mmap else None)
        except (OSError, ValueError):
            pass  # a damaged cache file: rebuild it
    value = make()
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        with atomic_open(path, "wb") as f:
            np.save(f, value)
    except OSError:
        return value  # a read-only dataset: no cache
    return np.load(path, allow_pickle=False, mmap_mode="r") if mmap else value


def as_tensor(array: np.ndarray) -> torch.Tensor:
    """A tensor over ``array`` without a copy; a read-only memory map stays read-only (indexing copies)."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="The given NumPy array is not writable")
        return torch.from_numpy(array)


def cached_model_frames(episode_file: str | os.PathLike, read_images: Callable[[], np.ndarray], height: int,
                        width: int) -> torch.Tensor:
    """``to_model_frames(read_images(), height, width)``, through the episode's frame cache (memory-mapped)."""
    path = cache_file(episode_file, f"frames_{height}x{width}")
    return as_tensor(load_cached(path, lambda: to_model_frames(read_images(), height, width).numpy(), mmap=True))
