"""Small planar geometry helpers shared by the town, the router and the env (SI units, radians)."""

from __future__ import annotations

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
