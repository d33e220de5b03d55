"""Past ego motion in the body frame of the current step, for the 12-step window."""

from __future__ import annotations

from collections import deque

import numpy as np

from agents.trajectory.spec import PAST_OFFSETS, SPAN_FRAMES
from vtg_gym.geometry import to_body_frame


class MotionHistory:
    """``push(x, y, yaw, speed)`` each step (world pose [m, rad], speed [m/s]); ``window()`` -> [12,3]
    past (x right, y forward, v) in the body frame of the newest pose, the oldest repeated until 23
    steps have been seen (the same windows ``agents.data.windows`` builds for training)."""

    def __init__(self, span: int = SPAN_FRAMES):
        self.poses: deque[tuple[float, float, float, float]] = deque(maxlen=span)

    def reset(self) -> None:
        self.poses.clear()

    def push(self, x: float, y: float, yaw: float, speed: float) -> None:
        self.poses.append((float(x), float(y), float(yaw), float(speed)))

    def window(self) -> np.ndarray:
        if not self.poses:
            raise RuntimeError("push a pose before asking for a window")
        n = len(self.poses)
        idx = [max(n - 1 + off, 0) for off in PAST_OFFSETS]
        p = np.asarray(self.poses)
        cx, cy, cyaw = p[-1, 0], p[-1, 1], p[-1, 2]
        body = to_body_frame(p[idx, :2], np.array([cx, cy]), cyaw)
        return np.concatenate([body, p[idx, 3:4]], axis=1).astype(np.float32)
