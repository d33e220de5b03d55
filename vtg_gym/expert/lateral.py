"""Lateral control: pure pursuit of the route's lane centre from the rear axle."""

from __future__ import annotations

import numpy as np

from vtg_gym.geometry import pure_pursuit
from vtg_gym.routing.route import Route


def point_at(route: Route, s: float) -> np.ndarray:
    """The route's centre-line point at arc length ``s`` [m]; past the goal, extrapolated straight along
    the final heading (so the look-ahead point never collapses onto the goal)."""
    if s >= route.length:
        yaw = float(route.yaw[-1])
        return route.goal + (s - route.length) * np.array([np.cos(yaw), np.sin(yaw)])
    s = max(s, 0.0)
    return np.array([np.interp(s, route.s, route.xy[:, 0]), np.interp(s, route.s, route.xy[:, 1])])


def pure_pursuit_angle(rear_xy: np.ndarray, yaw: float, target_xy: np.ndarray, wheelbase_m: float) -> float:
    """Bicycle-model steering angle [rad, left positive] whose arc from the rear axle passes through
    ``target_xy``: ``atan(2 L sin(alpha) / d)`` with ``alpha`` the target's bearing and ``d`` its distance."""
    rel = np.asarray(target_xy, float) - np.asarray(rear_xy, float)[:2]
    c, s = np.cos(yaw), np.sin(yaw)
    x, y = c * rel[0] + s * rel[1], -s * rel[0] + c * rel[1]
    d = max(float(np.hypot(x, y)), 1e-3)
    alpha = float(np.arctan2(y, x))
    return pure_pursuit(alpha, d, wheelbase_m)


def lookahead_distance(speed_m_s: float, min_m: float, gain_s: float, max_m: float) -> float:
    """Speed-dependent pure-pursuit look-ahead [m]."""
    return float(np.clip(min_m + gain_s * max(speed_m_s, 0.0), min_m, max_m))
