"""Per-step signals of a trajectory agent's plans, for the uncertainty study (``experiments.uncertainty``).

``PlanJump``: how far the plan moved since the previous step, at equal times. The previous plan's
points (at t-1 + 2, 4, ..., 44 steps) are interpolated to the current plan's times (t + 2, 4, ...),
moved into the current body frame with the odometry, and compared over the first ``points`` points.
A model that is sure of a scene plans the same path from one step to the next; one that is not may
jump between readings of it, whatever sigma it predicts.

``PlanSigma``: the plan's predicted standard deviations, read from a model's log-variances.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from vtg_gym.geometry import from_body_frame, to_body_frame

#: Plan points compared by ``PlanJump`` and averaged by the agent's lateral sigma: the first 1.5 s.
NEAR_POINTS = 11


def one_step_later(points: np.ndarray) -> np.ndarray:
    """[N, 2] points of a plan made one control step ago -> the same path at the times of this step's plan.

    Its point j (0-based) lies ``2 (j + 1) - 1`` steps ahead now, this step's point i ``2 (i + 1)``: halfway
    between its points i and i + 1 (the last one extrapolated one segment on, straight)."""
    points = np.asarray(points, float)
    beyond = points[-1] + (points[-1] - points[-2])
    return 0.5 * (points + np.vstack([points[1:], beyond]))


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
            between = one_step_later(self.previous)[:-1][: self.points]  # no extrapolated point
            now = np.asarray(plan_xy, float)[: len(between)]
            jump = float(np.linalg.norm(to_body_frame(between, origin, yaw) - now, axis=1).mean())
        self.previous = from_body_frame(np.asarray(plan_xy, float), origin, yaw)
        return jump


@dataclass(frozen=True)
class PlanSigma:
    """A plan's predicted uncertainty (``from_log_var``: the first sample's [22, 3] log-variances of x,
    y [m^2] and v [(m/s)^2]): ``per_point_m`` the mean sigma of x and y at each point [m] (the video's
    band), ``mean_m`` that over all points (the signal ``sigma_m``), ``lateral_m`` the sigma of x over
    the first ``NEAR_POINTS`` points (``sigma_lat_m``), ``speed_per_point_m_s`` the speed's sigma at
    each point [m/s] and ``speed_m_s`` its mean over all points (``sigma_v_m_s``, [m/s])."""

    per_point_m: np.ndarray
    mean_m: float
    lateral_m: float
    speed_per_point_m_s: np.ndarray
    speed_m_s: float

    @classmethod
    def from_log_var(cls, log_var: torch.Tensor) -> PlanSigma:
        sigma = torch.exp(0.5 * log_var[0]).double()
        xy, v = sigma[:, :2], sigma[:, 2]
        return cls(xy.mean(dim=1).numpy(), float(xy.mean()), float(xy[:NEAR_POINTS, 0].mean()), v.numpy(),
                   float(v.mean()))
