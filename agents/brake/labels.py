"""The brake watch's target: does the expert's plan halve the speed within the next second?

From the expert's plan at step t (22 points of x, y [m] and v [m/s], ``POINT_DT_S`` apart) and the
speed at t: a sample is a *moving* one when the speed is at least ``MIN_SPEED_M_S``, and a *brake* one
when the plan's speed ``HORIZON_S`` ahead is at most ``SPEED_RATIO`` of the current speed. At 10 m/s
that is braking at 4.7 m/s^2 or harder (the expert's comfortable braking is 2.5); at 4 m/s, 1.9 m/s^2.
Samples at rest are not trained on: the watch acts only while the vehicle moves.
"""

from __future__ import annotations

import math

import numpy as np

from agents.trajectory.spec import FUTURE_POINTS, POINT_DT_S

#: Below this speed a sample is not a moving one and the watch does not act [m/s].
MIN_SPEED_M_S = 1.0
#: How far ahead the plan's speed is read [s] (rounded up to a plan point: 8 x 0.133 s = 1.07 s).
HORIZON_S = 1.0
#: A brake sample's planned speed at the horizon is at most this share of the current speed.
SPEED_RATIO = 0.5


def horizon_point(horizon_s: float = HORIZON_S) -> int:
    """Index of the first plan point at or after ``horizon_s`` [s]."""
    if not 0 < horizon_s <= FUTURE_POINTS * POINT_DT_S:
        raise ValueError(f"the horizon must be in (0, {FUTURE_POINTS * POINT_DT_S:.2f}] s, got {horizon_s}")
    return min(FUTURE_POINTS, math.ceil(horizon_s / POINT_DT_S - 1e-9)) - 1


def brake_labels(plan: np.ndarray, speed: np.ndarray, horizon_s: float = HORIZON_S,
                 speed_ratio: float = SPEED_RATIO, min_speed_m_s: float = MIN_SPEED_M_S) -> tuple[np.ndarray, np.ndarray]:
    """(moving [T] bool, brake [T] bool) of an episode's expert plans [T,22,3] and speeds [T] [m/s]."""
    plan, speed = np.asarray(plan, np.float32), np.asarray(speed, np.float32)
    if plan.ndim != 3 or plan.shape[1:] != (FUTURE_POINTS, 3) or len(plan) != len(speed):
        raise ValueError(f"plan must be [T,{FUTURE_POINTS},3] beside speed [T], got {plan.shape} and {speed.shape}")
    if not 0 < speed_ratio < 1:
        raise ValueError(f"speed_ratio must be in (0, 1), got {speed_ratio}")
    moving = speed >= min_speed_m_s
    ahead = plan[:, horizon_point(horizon_s), 2]
    return moving, moving & (ahead <= speed_ratio * speed)
