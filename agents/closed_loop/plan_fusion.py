"""Temporal ensembling of plans: each step's path is blended with the paths planned before it.

A trajectory network plans from where the vehicle is and how it is heading. When a steering
perturbation swings the vehicle off its lane, the fresh plan starts from the new heading and steers
back only part of the way (``experiments.lateral_response``), while the plans made just before the
kick still lie along the lane. ``PlanFusion`` keeps a running blend of the plans in the world frame
(the odometry moves it into each step's body frame) and re-times it by the step that passed, then mixes
in the new plan with weight ``alpha = 1 - exp(-dt / time_constant_s)``: an exponential moving average
over the plans' overlapping times, the temporal ensembling of action chunks of ACT (Zhao et al. 2023)
applied to paths. Only the path (x, y) is blended; the speeds are the new plan's, so a stop is obeyed
at once.

A plan's points are ``STRIDE`` control steps apart; one control step later the blend's point j lies
at time ``2 j + 1`` steps ahead, halfway between the new plan's points j - 1 and j, so it is resampled
at the new plan's times by averaging neighbours (``plan_signals.one_step_later``, as ``PlanJump``
compares plans).
"""

from __future__ import annotations

import math

import numpy as np

from agents.closed_loop.plan_signals import one_step_later
from vtg_gym.geometry import from_body_frame, to_body_frame


class PlanFusion:
    """``update(plan [22, 3], x, y, yaw) -> plan [22, 3]``: the path blended with the earlier plans.

    time_constant_s: how long an earlier plan keeps weight (its weight falls by 1/e per this many
        seconds) [s]; 0: off (the new plan is returned as it is).
    dt_s: the control period [s].
    plan_origin_m: where the plans' origin lies ahead of the vehicle's origin (``TrackerGains.plan_origin_m``)
        [m]; the odometry ``(x, y, yaw)`` is the vehicle's.
    """

    def __init__(self, time_constant_s: float, dt_s: float, plan_origin_m: float = 0.0):
        time_constant_s = self.check_time_constant(time_constant_s)
        if not dt_s > 0:
            raise ValueError(f"dt_s must be > 0, got {dt_s}")
        self.time_constant_s = time_constant_s
        self.alpha = 1.0 if time_constant_s == 0 else 1.0 - math.exp(-dt_s / time_constant_s)
        self.plan_origin_m = float(plan_origin_m)
        self.reset()

    @staticmethod
    def check_time_constant(time_constant_s: float, name: str = "time_constant_s") -> float:
        """``time_constant_s`` as a float, or a ValueError that calls it ``name`` and names the valid values."""
        if not 0 <= time_constant_s < math.inf:
            raise ValueError(f"{name} must be >= 0 and finite (0: off), got {time_constant_s}")
        return float(time_constant_s)

    def reset(self) -> None:
        self._world: np.ndarray | None = None  # the blended path's points in the world frame

    def update(self, plan: np.ndarray, x: float, y: float, yaw: float) -> np.ndarray:
        plan = np.asarray(plan, dtype=np.float64)
        if self.alpha == 1.0:
            return plan
        origin = np.array([x, y])
        shift = np.array([0.0, self.plan_origin_m])  # plan frame -> the vehicle's body frame
        new = plan[:, :2] + shift
        if self._world is None:
            fused = new
        else:
            old = one_step_later(to_body_frame(self._world, origin, yaw))  # at the new plan's times
            fused = self.alpha * new + (1.0 - self.alpha) * old
        self._world = from_body_frame(fused, origin, yaw)
        out = plan.copy()
        out[:, :2] = fused - shift
        return out

