"""Where a road user's predicted footprints lie against a window of the ego's route: for each
predicted pose, the nearest route point, the distance beside and along the route from it, and the
footprint's half extents across and along the route. The expert's obstacle limit and the ``state``
observation's crossing features both read it (each with its own rule for what is in the path)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np


class RouteTrack(NamedTuple):
    """Per predicted pose j (arrays of J): ``near``, the index of the nearest window point;
    ``lateral`` [m], the distance beside the route there (unsigned); ``along`` [m], the signed
    distance along the route from that point; ``half_across`` and ``half_along`` [m], the footprint's
    half extents across and along the route; ``heading`` [rad], its heading relative to the route."""

    near: np.ndarray
    lateral: np.ndarray
    along: np.ndarray
    half_across: np.ndarray
    half_along: np.ndarray
    heading: np.ndarray


def track_against_route(pts: np.ndarray, route_yaw: np.ndarray, tangent: np.ndarray, centres: np.ndarray,
                        yaws: np.ndarray, length_m: float, width_m: float) -> RouteTrack:
    """``centres`` (J, 2) and ``yaws`` (J,) of a ``length_m`` x ``width_m`` footprint against the route
    window ``pts`` (M, 2) with headings ``route_yaw`` (M,) and unit ``tangent`` (M, 2)."""
    near = np.argmin(np.linalg.norm(centres[:, None, :] - pts[None, :, :], axis=2), axis=1)
    rel, t_near = centres - pts[near], tangent[near]
    lateral = np.abs(t_near[:, 0] * rel[:, 1] - t_near[:, 1] * rel[:, 0])
    along = t_near[:, 0] * rel[:, 0] + t_near[:, 1] * rel[:, 1]
    heading = yaws - route_yaw[near]
    c, s = np.abs(np.cos(heading)), np.abs(np.sin(heading))
    half_l, half_w = length_m / 2.0, width_m / 2.0
    return RouteTrack(near, lateral, along, half_l * s + half_w * c, half_l * c + half_w * s, heading)
