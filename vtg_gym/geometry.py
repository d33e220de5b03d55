"""Small planar geometry helpers shared by the town, the router, the env and the agents (SI units,
radians), and the suite's frames, in one place:

- **world**: x east, y north, yaw counter-clockwise from +x;
- **odometry** (the env's ``odometry`` observation, the ``state`` vector's "ahead" points): x
  *forward*, y *left* of a pose (``to_odometry_frame``);
- **trajectory** (the expert's ``expert_plan``, VTGNet's inputs and outputs, the tracker: the
  paper's convention): x *right*, y *forward* of a pose. ``(x_right, y_forward) = (-y_left,
  x_forward)``: ``odometry_to_trajectory``.
"""

from __future__ import annotations

import math

import numpy as np


def wrap_angle(a: float | np.ndarray) -> float | np.ndarray:
    """Wrap an angle (or an array of angles) to [-pi, pi)."""
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def unit(angle: float) -> np.ndarray:
    """The unit vector at ``angle`` (counter-clockwise from +x)."""
    return np.array([np.cos(angle), np.sin(angle)])


def right_of(direction: np.ndarray) -> np.ndarray:
    """The vector 90 degrees clockwise of ``direction`` (right-hand side when facing it)."""
    return np.array([direction[1], -direction[0]])


def resample_polyline(points: np.ndarray, spacing: float) -> np.ndarray:
    """Resample a polyline (N x 2) at (nearly) uniform arc-length ``spacing``, keeping both ends."""
    points = np.asarray(points, dtype=float)
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(int(np.ceil(s[-1] / spacing)), 1)
    t = np.linspace(0.0, s[-1], n + 1)
    return np.stack([np.interp(t, s, points[:, 0]), np.interp(t, s, points[:, 1])], axis=1)


def cubic_bezier(p0: np.ndarray, p1: np.ndarray, p2: np.ndarray, p3: np.ndarray, n: int) -> np.ndarray:
    """``n`` points of the cubic Bezier curve with control points p0..p3 (inclusive of the ends)."""
    t = np.linspace(0.0, 1.0, n)[:, None]
    return ((1 - t) ** 3) * p0 + 3 * ((1 - t) ** 2) * t * p1 + 3 * (1 - t) * t ** 2 * p2 + t ** 3 * p3


def arc_lengths(points: np.ndarray) -> np.ndarray:
    """Cumulative arc length along a polyline, starting at 0."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(seg)])


def headings(points: np.ndarray) -> np.ndarray:
    """Heading of a polyline at each point (forward difference; the last repeats)."""
    d = np.diff(points, axis=0)
    h = np.arctan2(d[:, 1], d[:, 0])
    return np.concatenate([h, h[-1:]])


def yaw_to_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """PyBullet quaternion (x, y, z, w) of a rotation by ``yaw`` about +z."""
    return (0.0, 0.0, float(np.sin(yaw / 2.0)), float(np.cos(yaw / 2.0)))


def to_body_frame(points_xy: np.ndarray, origin_xy: np.ndarray, yaw: np.ndarray | float) -> np.ndarray:
    """World points [..., 2] -> trajectory-frame (x right, y forward) [..., 2] of the pose (origin_xy, yaw).

    ``origin_xy`` [..., 2] and ``yaw`` [...] broadcast against ``points_xy``'s leading axes.
    """
    d = np.asarray(points_xy, dtype=np.float64) - np.asarray(origin_xy, dtype=np.float64)
    c, s = np.cos(yaw), np.sin(yaw)
    forward = d[..., 0] * c + d[..., 1] * s
    right = d[..., 0] * s - d[..., 1] * c
    return np.stack([right, forward], axis=-1)


def from_body_frame(points_body: np.ndarray, origin_xy: np.ndarray, yaw: np.ndarray | float) -> np.ndarray:
    """Inverse of ``to_body_frame``: trajectory-frame (x right, y forward) [..., 2] -> world [..., 2]."""
    p = np.asarray(points_body, dtype=np.float64)
    c, s = np.cos(yaw), np.sin(yaw)
    wx = p[..., 1] * c + p[..., 0] * s
    wy = p[..., 1] * s - p[..., 0] * c
    return np.stack([wx, wy], axis=-1) + np.asarray(origin_xy, dtype=np.float64)


def to_odometry_frame(points_xy: np.ndarray, origin_xy: np.ndarray, yaw: np.ndarray | float) -> np.ndarray:
    """World points [..., 2] -> odometry-frame (x forward, y left) [..., 2] of the pose (origin_xy, yaw)."""
    d = np.asarray(points_xy, dtype=np.float64) - np.asarray(origin_xy, dtype=np.float64)
    c, s = np.cos(yaw), np.sin(yaw)
    return np.stack([c * d[..., 0] + s * d[..., 1], -s * d[..., 0] + c * d[..., 1]], axis=-1)


def odometry_to_trajectory(points: np.ndarray) -> np.ndarray:
    """Odometry-frame (x forward, y left) [..., 2] -> trajectory-frame (x right, y forward) [..., 2]."""
    p = np.asarray(points)
    return np.stack([-p[..., 1], p[..., 0]], axis=-1)


def pure_pursuit(alpha_rad: float, distance_m: float, wheelbase_m: float) -> float:
    """The pure-pursuit law (Coulter 1992): the bicycle-model steering angle [rad] whose arc from the
    rear axle reaches a target at bearing ``alpha_rad`` and distance ``distance_m`` from it,
    ``atan(2 L sin(alpha) / d)``; the angle has the sign of ``alpha``. Every pure pursuit of the suite
    (the expert's steering and its recovery rollouts, the trajectory tracker, the traffic video's
    driver, the synthetic fixture's expert) calls this one; each keeps its own look-ahead and gains."""
    return math.atan2(2.0 * wheelbase_m * math.sin(alpha_rad), distance_m)
