"""Where each cell of the hazard network's output meets the road, in the vehicle's frame.

A road user stands on the ground, so the lowest cell of its image region lies where the camera's ray
through that cell's bottom edge meets the road plane. With the camera's pose on the vehicle
(``vtg_gym.vehicles.spec.CameraMount``: forward and height from the vehicle's origin, the centre of the
wheelbase on the ground; pitch, negative looking down) and its optics (``vtg_gym.sensors.camera
.CameraConfig``), each cell gets a point (right, forward) [m] from the vehicle's origin, the frame the
plans are in; a cell at or above the horizon, or farther than ``max_range_m``, gets none (NaN).

    grid = ground_grid((44, 100), camera, mount)       # the network's output grid at the camera's optics
    grid.right_m[i, j], grid.forward_m[i, j]           # the ground under cell (i, j)'s bottom edge
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vtg_gym.sensors.camera import CameraConfig
from vtg_gym.vehicles.spec import CameraMount

#: Cells whose ground point is farther than this are left out [m]: there a cell's height spans many
#: metres of road, too coarse to place anything.
MAX_RANGE_M = 60.0


@dataclass(frozen=True)
class GroundGrid:
    """The ground point under the bottom edge of each cell of an (h, w) grid over the image [m]."""

    right_m: np.ndarray    # [h,w] to the vehicle's right of its origin; NaN where the ray misses the road
    forward_m: np.ndarray  # [h,w] ahead of its origin; NaN likewise
    depth_m: np.ndarray    # [h,w] the point's depth along the camera's axis; NaN likewise
    cells_per_m: float     # rows of cells a thing 1 m tall spans at 1 m depth (divide by the depth)

    def rows_spanned(self, height_m: float) -> np.ndarray:
        """[h,w] how many rows of cells a thing ``height_m`` tall, standing at each cell's ground point,
        spans in the image (NaN where the cell has no ground point)."""
        return self.cells_per_m * height_m / self.depth_m


def ground_grid(grid: tuple[int, int], camera: CameraConfig, mount: CameraMount,
                max_range_m: float = MAX_RANGE_M) -> GroundGrid:
    """Ground points of a ``grid`` of equal cells over the whole ``camera`` image (any image size the
    network resized it to keeps the camera's angles, so only the grid and the optics matter)."""
    gh, gw = grid
    if gh < 1 or gw < 1:
        raise ValueError(f"the grid needs at least one cell per side, got {grid}")
    tan_x = math.tan(math.radians(camera.fov_deg) / 2)            # half the width at unit depth
    tan_y = tan_x * camera.height / camera.width                   # half the height (square pixels)
    xn = ((np.arange(gw) + 0.5) / gw * 2 - 1) * tan_x              # cell centres, right at unit depth
    yn = ((np.arange(gh) + 1.0) / gh * 2 - 1) * tan_y              # bottom edges, down at unit depth
    xn, yn = np.meshgrid(xn, yn)
    pitch = math.radians(mount.pitch_deg)
    down = yn * math.cos(pitch) - math.sin(pitch)                   # the ray's fall per unit of depth
    ahead = math.cos(pitch) + yn * math.sin(pitch)                  # its run forward per unit of depth
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(down > 1e-6, mount.height_m / down, np.nan)
    forward = mount.forward_m + t * ahead
    right = t * xn
    far = ~(np.hypot(forward, right) <= max_range_m)
    forward[far], right[far], t[far] = np.nan, np.nan, np.nan
    return GroundGrid(right, forward, t, gh / (2 * tan_y))
