"""A wet road: darker asphalt that mirrors the scene and the sky.

The reflection is screen-space: a wet ground pixel at row i shows the pixel at row 2 h - i, mirrored
about the horizon row h (measured from the depth buffer at the image centre; the small roll of a
turning car is ignored). For a flat mirror that is exact for distant things and close enough for near
ones at this resolution. Rows whose mirror lies above the image reflect
the sky at the same angle. The reflection is strong at grazing angles (near the horizon) and weak
looking down (a Fresnel-like falloff), and smeared vertically like a rough wet surface.
"""

from __future__ import annotations

import numpy as np

from vtg_gym.render.frame import MARKING, ROAD, SIDEWALK
from vtg_gym.weather.presets import WetRoad
from vtg_gym.weather.sky import SkyPainter


class WetRoadEffect:
    """Applies ``wet`` to planar float32 images (3, H, W) of ``height`` x ``width`` pixels."""

    def __init__(self, wet: WetRoad, height: int, width: int, sky: SkyPainter):
        self.wet = wet
        self.height = height
        self.sky = sky
        self.enabled = wet.wetness > 0
        w = np.zeros(256, np.float32)
        w[ROAD] = w[MARKING] = wet.wetness
        w[SIDEWALK] = wet.wetness * wet.sidewalk
        self._class_wetness = w
        self._rows = np.arange(height)
        self._cols = np.arange(width)
        self._smear = max(1, int(round(wet.smear * height)))
        self._falloff_rows = max(wet.grazing_falloff * height, 1e-6)

    def apply(self, img: np.ndarray, surface: np.ndarray, horizon_row: float,
              sun: tuple[float, float, np.ndarray] | None = None) -> np.ndarray:
        """Darken the wet surfaces of ``img`` (3, H, W) and add their reflection, in place, on the rows
        below the horizon (the only ones the ground can be in). ``sun``: (row, col, RGB (3,) 0..255) of
        the sun in the image, for its glare streak on the road."""
        if not self.enabled:
            return img
        h = self.height
        i0 = min(h, max(0, int(np.floor(horizon_row)) + 1))
        if i0 >= h:
            return img
        wet = np.take(self._class_wetness, surface[i0:])  # (H - i0, W)
        rows = self._rows[i0:]
        m = int(round(2.0 * horizon_row))
        src = m - rows
        refl = img[:, np.minimum(np.maximum(src, 0), h - 1), :]
        above = src < 0  # the mirror row is above the image: it reflects the sky
        if above.any():
            refl[:, above, :] = self.sky.mirrored_rows(horizon_row)[:, i0:][:, above, None]
        s = self._smear
        if s < len(rows):
            refl[:, s:, :] += refl[:, :-s, :]
            refl[:, s:, :] *= 0.5
        below = rows - horizon_row
        wt = self.wet
        strength = (wt.min_reflection + (wt.reflectivity - wt.min_reflection)
                    * np.exp(-below / self._falloff_rows)).astype(np.float32)
        part = img[:, i0:]
        part *= 1.0 - wt.darken * wet
        part += refl * (wet * strength[:, None])
        if sun is not None and wt.sun_glare > 0:
            row, col, rgb = sun
            mirror = 2.0 * horizon_row - row
            gy = np.exp(-(((rows - mirror) / (wt.sun_glare_length * h)) ** 2)).astype(np.float32)
            gx = np.exp(-(((self._cols - col) / max(wt.sun_glare_width * h, 0.5)) ** 2)).astype(np.float32)
            part += (rgb * wt.sun_glare)[:, None, None] * (wet * np.outer(gy, gx))
        return img
