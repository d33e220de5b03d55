"""World <-> body frame. World: x east, y north, yaw counter-clockwise from +x. Body frame at a pose:
x lateral, positive to the RIGHT of the vehicle; y longitudinal, positive FORWARD; metres."""

from __future__ import annotations

import numpy as np


def to_body_frame(points_xy: np.ndarray, origin_xy: np.ndarray, yaw: np.ndarray | float) -> np.ndarray:
    """World points [..., 2] -> body-frame (x right, y forward) [..., 2] of the pose (origin_xy, yaw).

    ``origin_xy`` [..., 2] and ``yaw`` [...] broadcast against ``points_xy``'s leading axes.
    """
    d = np.asarray(points_xy, dtype=np.float64) - np.asarray(origin_xy, dtype=np.float64)
    c, s = np.cos(yaw), np.sin(yaw)
    forward = d[..., 0] * c + d[..., 1] * s
    right = d[..., 0] * s - d[..., 1] * c
    return np.stack([right, forward], axis=-1)


def from_body_frame(points_body: np.ndarray, origin_xy: np.ndarray, yaw: np.ndarray | float) -> np.ndarray:
    """Inverse of ``to_body_frame``: body-frame (x right, y forward) [..., 2] -> world [..., 2]."""
    p = np.asarray(points_body, dtype=np.float64)
    c, s = np.cos(yaw), np.sin(yaw)
    wx = p[..., 1] * c + p[..., 0] * s
    wy = p[..., 1] * s - p[..., 0] * c
    return np.stack([wx, wy], axis=-1) + np.asarray(origin_xy, dtype=np.float64)
