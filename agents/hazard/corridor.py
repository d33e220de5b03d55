"""Whether points on the road lie in the corridor the plan's path sweeps, and how far along it.

The plan's path (x right, y forward [m] from the vehicle's origin) is a polyline from the origin; a
point's place on it is the nearest point of the polyline: ``along_m``, the path length to there, and
``offset_m``, the distance from it. A vehicle ``width_m`` wide sweeps the points whose offset is below
half its width; the watch adds a margin for the walker's next steps and its own errors.
"""

from __future__ import annotations

import numpy as np


def path_coordinates(points: np.ndarray, path_xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(along_m [M], offset_m [M]) of ``points`` [M,2] (right, forward [m]) on the polyline from the
    origin through ``path_xy`` [P,2]. Zero-length segments (a plan at rest) are points."""
    points = np.asarray(points, np.float64).reshape(-1, 2)
    path = np.vstack([np.zeros((1, 2)), np.asarray(path_xy, np.float64).reshape(-1, 2)])
    a, b = path[:-1], path[1:]                                   # [S,2] segment ends
    seg = b - a
    length = np.hypot(seg[:, 0], seg[:, 1])
    start = np.concatenate([[0.0], np.cumsum(length)[:-1]])      # path length to each segment's start
    rel = points[:, None, :] - a[None]                            # [M,S,2]
    t = np.clip(np.einsum("msk,sk->ms", rel, seg) / np.maximum(length ** 2, 1e-12), 0.0, 1.0)
    nearest = a[None] + t[..., None] * seg[None]
    dist = np.hypot(*(points[:, None, :] - nearest).transpose(2, 0, 1))  # [M,S]
    k = np.argmin(dist, axis=1) if len(seg) else np.zeros(len(points), int)
    rows = np.arange(len(points))
    return start[k] + t[rows, k] * length[k], dist[rows, k]


def stopping_reach_m(speed_m_s: float, reaction_s: float, decel_m_s2: float, gap_m: float) -> float:
    """How far ahead of its front the vehicle must look to stop ``gap_m`` short of a hazard: the
    distance covered in ``reaction_s`` plus the braking distance at ``decel_m_s2`` [m]."""
    v = max(float(speed_m_s), 0.0)
    return v * reaction_s + v * v / (2.0 * decel_m_s2) + gap_m
