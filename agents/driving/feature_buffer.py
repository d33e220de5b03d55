"""A rolling buffer of per-frame CNN features, so each control step runs the CNN on one new frame.

The window at step t uses frames t-22, t-20, ..., t. The buffer keeps the last 23 frames and, per
command branch, the features it has computed for them. ``window(branch)`` encodes only the frames of
the window that this branch has not encoded yet: with a steady command that is the newest frame alone
(its predecessors of the same parity were the newest frames of earlier steps). After a command
switch the new branch encodes the window's missing frames once, in one batch.

Before 23 frames have been seen, the window repeats the oldest frame (as ``MotionHistory`` does).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable

import torch

from agents.trajectory.spec import PAST_OFFSETS, SPAN_FRAMES

Encode = Callable[[int, torch.Tensor], torch.Tensor]  # (branch, frames [F,3,H,W]) -> features [F,D]


class RollingFeatureBuffer:
    """``push(frame)`` each control step, then ``window(branch)`` -> features [12, D]."""

    def __init__(self, encode: Encode, span: int = SPAN_FRAMES):
        self.encode = encode
        self.span = span
        self.frames: deque[torch.Tensor] = deque(maxlen=span)
        self.features: dict[int, dict[int, torch.Tensor]] = {}
        self.count = 0            # frames pushed so far; the newest has id count - 1
        self.encoded_frames = 0   # frames run through the CNN (for tests and logs)

    def reset(self) -> None:
        self.frames.clear()
        self.features.clear()
        self.count = 0

    def push(self, frame: torch.Tensor) -> None:
        """Add the newest camera frame [3,H,W] (uint8 or float, as the model's encoder takes)."""
        self.frames.append(frame)
        self.count += 1
        oldest = self.count - len(self.frames)
        for cache in self.features.values():
            for fid in [f for f in cache if f < oldest]:
                del cache[fid]

    def window_ids(self) -> list[int]:
        """Frame ids of the current window, oldest first (clamped to the oldest frame kept)."""
        if self.count == 0:
            raise RuntimeError("push a frame before asking for a window")
        newest = self.count - 1
        oldest = self.count - len(self.frames)
        return [max(newest + off, oldest) for off in PAST_OFFSETS]

    @torch.no_grad()
    def window(self, branch: int) -> torch.Tensor:
        """Features [12, D] of the current window for ``branch``, encoding only what is missing."""
        ids = self.window_ids()
        cache = self.features.setdefault(branch, {})
        missing = sorted({i for i in ids if i not in cache})
        if missing:
            oldest = self.count - len(self.frames)
            batch = torch.stack([self.frames[i - oldest] for i in missing])
            feats = self.encode(branch, batch)
            self.encoded_frames += len(missing)
            for i, f in zip(missing, feats):
                cache[i] = f
        return torch.stack([cache[i] for i in ids])
