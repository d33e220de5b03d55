"""The sky: a vertical gradient anchored at the measured horizon, an optional afterglow band, and (when
the camera pose is known) the sun's disc and glow.

Images here are planar float32 arrays (3, H, W) in 0..255, as ``WeatherRenderer`` keeps them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from vtg_gym.weather.presets import Sky


class SkyPainter:
    """Sky colours per row, relative to the horizon, precomputed once for an image height.

    The table covers heights above the horizon from -3H to +4H rows; rows below the horizon (far
    ground beyond the camera's far plane) get the horizon colour.
    """

    def __init__(self, sky: Sky, height: int):
        self.height = height
        self._off = 3 * height
        k = np.arange(-3 * height, 4 * height + 1, dtype=np.float64)  # rows above the horizon
        t = np.clip(k / max(sky.zenith_height * height, 1e-6), 0.0, 1.0)
        ease = t * (2.0 - t)  # most of the change near the horizon
        zen, hor = np.asarray(sky.zenith), np.asarray(sky.horizon)
        col = hor[:, None] + (zen - hor)[:, None] * ease[None, :]
        glow = np.exp(-np.maximum(k, 0.0) / max(sky.horizon_glow_height * height, 1e-6))
        col = col + np.asarray(sky.horizon_glow)[:, None] * glow[None, :]
        self._lut = (255.0 * col).astype(np.float32)  # (3, 7H + 1): column j is j - 3H rows above

    def _base(self, horizon_row: float) -> int:
        """The horizon row rounded, and kept where the table covers every image row."""
        return min(3 * self.height, max(-2 * self.height, int(round(horizon_row))))

    def rows(self, horizon_row: float) -> np.ndarray:
        """Sky colour of each image row (3, H) for a horizon at ``horizon_row`` (a view of the table)."""
        start = self._base(horizon_row) + self._off  # table column of row 0
        return self._lut[:, start - self.height + 1:start + 1][:, ::-1]

    def mirrored_rows(self, horizon_row: float) -> np.ndarray:
        """The sky a flat mirror at each image row reflects (3, H): the colour at the same angle above
        the horizon as the row is below it (a view of the table)."""
        start = self._off - self._base(horizon_row)
        return self._lut[:, start:start + self.height]


class SunGlow:
    """The sun's disc and the glow around it, for a camera whose pose is known.

    ``direction`` points towards the sun in the world frame (the preset's light direction). The glow
    is exp(-angle^2 / glow^2) of the angle between a pixel's ray and the sun.
    """

    def __init__(self, sky: Sky, direction: tuple[float, float, float], height: int, width: int, fov_deg: float):
        d = np.asarray(direction, np.float64)
        self.sun = d / np.linalg.norm(d)
        self._sun_xyz = tuple(float(c) for c in self.sun)
        self.color = (255.0 * np.asarray(sky.sun_color, np.float32))[:, None, None]
        self.strength = float(sky.sun_glow)
        self.enabled = self.strength > 0 or any(c > 0 for c in sky.sun_color)
        fx = (width / 2) / math.tan(math.radians(fov_deg) / 2)
        self._fx, self._cx, self._cy = fx, width / 2 - 0.5, height / 2 - 0.5
        self._rays = None
        if self.enabled:
            u = (np.arange(width) + 0.5 - width / 2) / fx
            v = (np.arange(height) + 0.5 - height / 2) / fx
            uu, vv = np.meshgrid(u, v)
            n = np.sqrt(1.0 + uu * uu + vv * vv)
            self._rays = np.stack([uu / n, vv / n, 1.0 / n]).astype(np.float32)  # camera: right, down, forward
        self._glow_k = 2.0 / math.radians(sky.sun_glow_deg) ** 2  # exp(-2 (1 - cos a) / s^2) ~ exp(-a^2 / s^2)
        self._cos_disc = math.cos(math.radians(sky.sun_radius_deg))
        self._disc_soft = max(1e-6, math.cos(math.radians(sky.sun_radius_deg * 0.6)) - self._cos_disc)
        # Skip the work when the sun is farther from every ray than three glow widths.
        half_diag = math.atan(math.hypot(width / 2, height / 2) / fx)
        self._cos_skip = math.cos(min(math.pi, half_diag + 3.0 * math.radians(sky.sun_glow_deg)))

    def view(self, forward: np.ndarray, up: np.ndarray) -> "SunView | None":
        """Where the sun is for a camera looking along ``forward`` with ``up`` (world frame), with its
        glow and disc maps; None when this sky has no sun or the sun is well out of view."""
        if not self.enabled:
            return None
        fx, fy, fz = (float(c) for c in forward)
        ux, uy, uz = (float(c) for c in up)
        right = (fy * uz - fz * uy, fz * ux - fx * uz, fx * uy - fy * ux)  # forward x up
        sx, sy, sz = self._sun_xyz
        s = (sx * right[0] + sy * right[1] + sz * right[2], -(sx * ux + sy * uy + sz * uz), sx * fx + sy * fy + sz * fz)
        if s[2] < self._cos_skip:
            return None
        r = self._rays
        cos_a = r[0] * s[0] + r[1] * s[1] + r[2] * s[2]
        glow = np.exp((cos_a - 1.0) * self._glow_k) * self.strength
        disc = np.maximum(cos_a - self._cos_disc, 0.0)
        disc *= 1.0 / self._disc_soft
        np.minimum(disc, 1.0, out=disc)
        row = self._fx * s[1] / s[2] + self._cy
        col = self._fx * s[0] / s[2] + self._cx
        return SunView(float(row), float(col), glow, disc)


@dataclass(frozen=True)
class SunView:
    """The sun in one frame: its pixel position (row, col; may lie outside the image), and the glow
    (0..``Sky.sun_glow``) and disc (0..1) weights per pixel (H, W)."""

    row: float
    col: float
    glow: np.ndarray
    disc: np.ndarray
