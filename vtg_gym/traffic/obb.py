"""Oriented rectangles (footprints) in the plane, vectorised: distances and overlaps.

A footprint is a centre (x, y), a yaw, a half length (along yaw) and a half width. Every function
broadcasts over leading dimensions with numpy.
"""

from __future__ import annotations

import numpy as np


def point_distance(points: np.ndarray, centre: np.ndarray, yaw: np.ndarray, half_l: np.ndarray,
                   half_w: np.ndarray) -> np.ndarray:
    """Distance from points (..., 2) to footprints (broadcast against ``points[..., 0]``); 0 inside."""
    c, s = np.cos(yaw), np.sin(yaw)
    dx = points[..., 0] - centre[..., 0]
    dy = points[..., 1] - centre[..., 1]
    along = np.abs(c * dx + s * dy) - half_l
    across = np.abs(-s * dx + c * dy) - half_w
    return np.hypot(np.maximum(along, 0.0), np.maximum(across, 0.0))


def corners(centre: np.ndarray, yaw: np.ndarray, half_l: np.ndarray, half_w: np.ndarray) -> np.ndarray:
    """The four corners (..., 4, 2), counter-clockwise."""
    c, s = np.cos(yaw)[..., None], np.sin(yaw)[..., None]
    sl = np.array([1.0, -1.0, -1.0, 1.0])
    sw = np.array([1.0, 1.0, -1.0, -1.0])
    lx = sl * np.asarray(half_l)[..., None]
    wy = sw * np.asarray(half_w)[..., None]
    x = centre[..., 0:1] + c * lx - s * wy
    y = centre[..., 1:2] + s * lx + c * wy
    return np.stack([x, y], axis=-1)


def overlap(ca: np.ndarray, yaw_a: np.ndarray, hl_a: np.ndarray, hw_a: np.ndarray,
            cb: np.ndarray, yaw_b: np.ndarray, hl_b: np.ndarray, hw_b: np.ndarray) -> np.ndarray:
    """Whether footprints a and b intersect (separating axis test), elementwise over pairs."""
    pa = corners(ca, yaw_a, hl_a, hw_a)
    pb = corners(cb, yaw_b, hl_b, hw_b)
    hit = np.ones(np.broadcast(yaw_a, yaw_b).shape, dtype=bool)
    for yaw in (yaw_a, yaw_b):
        for ang in (yaw, yaw + np.pi / 2):
            axis = np.stack([np.cos(ang), np.sin(ang)], axis=-1)[..., None, :]
            qa = (pa * axis).sum(-1)
            qb = (pb * axis).sum(-1)
            hit &= (qa.max(-1) >= qb.min(-1)) & (qb.max(-1) >= qa.min(-1))
    return hit


class Footprints:
    """A set of moving footprints: centre (n, 2), yaw, half length, half width, velocity (n, 2)."""

    def __init__(self, centre, yaw, half_l, half_w, velocity):
        self.centre = np.asarray(centre, dtype=float).reshape(-1, 2)
        n = len(self.centre)
        self.yaw = _vector(yaw, n)
        self.half_l = _vector(half_l, n)
        self.half_w = _vector(half_w, n)
        self.velocity = np.asarray(velocity, dtype=float).reshape(-1, 2)

    def __len__(self) -> int:
        return len(self.centre)

    @staticmethod
    def empty() -> "Footprints":
        return Footprints(np.zeros((0, 2)), np.zeros(0), np.zeros(0), np.zeros(0), np.zeros((0, 2)))

    @staticmethod
    def concat(parts: list["Footprints"]) -> "Footprints":
        return Footprints(np.concatenate([p.centre for p in parts]), np.concatenate([p.yaw for p in parts]),
                          np.concatenate([p.half_l for p in parts]), np.concatenate([p.half_w for p in parts]),
                          np.concatenate([p.velocity for p in parts]))

    def distance_to(self, points: np.ndarray) -> np.ndarray:
        """Distance (n, k) from each footprint to each of points (k, 2)."""
        return point_distance(points[None, :, :], self.centre[:, None, :], self.yaw[:, None],
                              self.half_l[:, None], self.half_w[:, None])


def vehicle_footprint(spec) -> tuple[float, float]:
    """Length and width [m] of the rectangle that holds a vehicle's body and its wheels (a
    ``VehicleSpec``: the motorcycle's 0.9 m track with 0.14 m tyres is wider than its 0.8 m body)."""
    length = max(spec.length_m, spec.wheelbase_m + 2.0 * spec.wheel_radius_m)
    width = max(spec.width_m, spec.track_m + spec.wheel_width_m)
    return float(length), float(width)


def _vector(x, n: int) -> np.ndarray:
    a = np.asarray(x, dtype=float)
    return a.reshape(n) if a.size == n and a.ndim <= 1 else np.full(n, float(a))
