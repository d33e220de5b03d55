"""Where another road user will be: its footprint centres and headings at given times, along its
``Obstacle.path`` at its current speed when the traffic tells its way ahead (standing still at the
path's end), else at constant velocity and heading. The expert plans with it, and the ``state``
observation's crossing features use it."""

from __future__ import annotations

import numpy as np

from vtg_gym.traffic.base import Obstacle


def _path_arrays(ob: Obstacle) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    pts = np.asarray(ob.path, float).reshape(-1, 2)
    seg = np.diff(pts, axis=0)
    along = np.concatenate([[0.0], np.cumsum(np.hypot(seg[:, 0], seg[:, 1]))])
    yaw = np.arctan2(seg[:, 1], seg[:, 0]) if len(seg) else np.array([ob.yaw])
    yaw = np.concatenate([yaw, yaw[-1:]])
    if len(seg):
        yaw[0] = ob.yaw
    return pts, along, yaw


def predict(ob: Obstacle, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Footprint centres (J, 2) and headings (J,) of ``ob`` at ``times`` [s]: along its path at its
    current speed (standing still at the path's end), else at constant velocity and heading."""
    times = np.asarray(times, float)
    pos, vel = np.asarray(ob.position, float), np.asarray(ob.velocity, float)
    if len(ob.path) >= 2:
        pts, along, yaw = _path_arrays(ob)
        d = np.minimum(float(np.hypot(*vel)) * times, along[-1])
        x = np.interp(d, along, pts[:, 0])
        y = np.interp(d, along, pts[:, 1])
        k = np.minimum(np.searchsorted(along, d, side="right") - 1, len(yaw) - 1)
        return np.stack([x, y], axis=1), yaw[np.maximum(k, 0)]
    return pos[None, :] + times[:, None] * vel[None, :], np.full(len(times), ob.yaw)
