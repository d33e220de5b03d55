"""Per-step signals of a trajectory agent's plans, for the uncertainty study (``experiments.uncertainty``).

``PlanJump``: how far the plan moved since the previous step, at equal times. The previous plan's
points (at t-1 + 2, 4, ..., 44 steps) are interpolated to the current plan's times (t + 2, 4, ...),
moved into the current body frame with the odometry, and compared over the first ``points`` points.
A model that is sure of a scene plans the same path from one step to the next; one that is not may
jump between readings of it, whatever sigma it predicts.
"""

from __future__ import annotations

import numpy as np

from vtg_gym.geometry import from_body_frame, to_body_frame

#: Plan points compared by ``PlanJump`` and averaged by the agent's lateral sigma: the first 1.5 s.
NEAR_POINTS = 11


class PlanJump:
    """``update(plan_xy [22,2], x, y, yaw)`` -> the mean distance [m] between this plan and the
    previous one over the first ``points`` points, or None at an episode's first step."""

    def __init__(self, points: int = NEAR_POINTS):
        self.points = int(points)
        self.previous: np.ndarray | None = None   # the previous plan's points in the world frame

    def reset(self) -> None:
        self.previous = None

    def update(self, plan_xy: np.ndarray, x: float, y: float, yaw: float) -> float | None:
        origin = np.array([x, y])
        jump = None
        if self.previous is not None:
            # previous point j (0-based) is at t-1 + 2(j+1) steps; current point i at t + 2(i+1):
            # halfway between previous points i and i+1
            between = 0.5 * (self.previous[:-1] + self.previous[1:])[: self.points]
            now = np.asarray(plan_xy, float)[: len(between)]
            jump = float(np.linalg.norm(to_body_frame(between, origin, yaw) - now, axis=1).mean())
        self.previous = from_body_frame(np.asarray(plan_xy, float), origin, yaw)
        return jump
