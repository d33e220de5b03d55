"""The weather as image-space effects on a rendered ``Frame``, from its depth buffer and surface classes.

Per frame, on a planar float32 copy of the image (3, H, W):

1. the horizon row is fitted from the ground pixels' depth (``horizon.HorizonEstimator``);
2. sky pixels get the preset's gradient anchored at that horizon, and the sun when the pose is known;
3. wet roads are darkened and mirror the scene about the horizon (``wet.WetRoadEffect``);
4. distance fog: every non-sky pixel fades to the fog colour with exp(-density * distance), the
   distance along its ray from the depth buffer's depth along the optical axis;
5. veiling glare of the sun over the scene (pose known only);
6. rain: falling streaks and droplets on the lens (``rain.LensRain``, drawn from the seed);
7. the colour grade (``grade.Grader``) turns it into the uint8 H x W x 3 observation.

Everything is vectorised numpy and deterministic: the only randomness is the rain layout, drawn once
from ``seed``; the streaks move by a whole number of pixels per call (``frame_index`` counts calls).
"""

from __future__ import annotations

import math
from typing import Protocol

import numpy as np

from vtg_gym.render.frame import SKY, Frame
from vtg_gym.weather.grade import Grader
from vtg_gym.weather.horizon import HorizonEstimator
from vtg_gym.weather.presets import WeatherPreset
from vtg_gym.weather.rain import LensRain
from vtg_gym.weather.sky import SkyPainter, SunGlow
from vtg_gym.weather.wet import WetRoadEffect

#: Camera pitch [deg] assumed for the horizon when too little ground is in view to measure it.
FALLBACK_PITCH_DEG = -8.0
#: Share of the sun's glow that also veils the scene (lens glare), not only the sky.
VEILING_GLARE = 0.3
#: The sun disc is this much brighter than full scale before clipping, so its reflection shows.
SUN_DISC_GAIN = 3.0


class Pose(Protocol):
    """What the sun needs of a camera pose (``vtg_gym.sensors.camera.CameraPose`` is one)."""

    forward: np.ndarray
    up: np.ndarray


class WeatherRenderer:
    """Applies ``preset`` to the frames of one camera (``height`` x ``width`` pixels, horizontal field of
    view ``fov_deg``, far plane ``far_m``) for one episode. Random details come from ``seed`` only, so
    the same seed and the same frames give the same images, bit for bit.

    frame_index: how many frames this renderer has made (the rain streaks fall with it).
    last_horizon_row: the horizon row measured in the last frame (pixel-centre rows; for diagnostics).
    """

    def __init__(self, preset: WeatherPreset, height: int, width: int, far_m: float, seed: int,
                 fov_deg: float = 90.0):
        self.preset = preset
        self.height, self.width = height, width
        self.far_m = far_m
        self.seed = seed
        self.frame_index = 0
        fx = (width / 2) / math.tan(math.radians(fov_deg) / 2)
        fallback = height / 2 - 0.5 + fx * math.tan(math.radians(FALLBACK_PITCH_DEG))
        self.horizon = HorizonEstimator(height, width, fallback)
        self.sky = SkyPainter(preset.sky, height)
        self.sun = SunGlow(preset.sky, preset.lighting.direction, height, width, fov_deg)
        self.wet = WetRoadEffect(preset.wet, height, width, self.sky)
        self.rain = LensRain(preset.rain, height, width, seed)
        self.grader = Grader(preset.grade, height, width)
        u = (np.arange(width) + 0.5 - width / 2) / fx
        v = (np.arange(height) + 0.5 - height / 2) / fx
        self._ray_len = np.sqrt(1.0 + u[None, :] ** 2 + v[:, None] ** 2).astype(np.float32)  # distance / depth
        f = preset.fog
        self._fog_color = (255.0 * np.asarray(f.color, np.float32))[:, None, None]
        self._fog_on = f.density_per_m > 0
        self._sun_color = self.sun.color
        self.last_horizon_row = fallback

    def apply(self, frame: Frame, pose: Pose | None = None) -> np.ndarray:
        """The observation (uint8 H x W x 3) of ``frame`` under this weather. ``pose`` (the camera's
        forward and up vectors in the world frame) places the sun; without it there is no sun disc."""
        p = self.preset
        img = np.ascontiguousarray(frame.rgb.transpose(2, 0, 1), dtype=np.float32)
        sky_px = frame.surface == SKY
        sky = sky_px.astype(np.float32)
        row, _ = self.horizon.fit(frame.depth_m, frame.surface)
        self.last_horizon_row = row
        sun = self.sun.view(pose.forward, pose.up) if pose is not None else None
        sky_in = np.flatnonzero(sky_px.any(axis=1))
        if sky_in.size:  # paint only the rows that have sky
            r1 = int(sky_in[-1]) + 1
            colour = self.sky.rows(row)[:, :r1, None]
            if sun is not None:
                colour = colour + self._sun_color * (sun.glow[:r1] + SUN_DISC_GAIN * sun.disc[:r1])
            top = img[:, :r1]
            top += (colour - top) * sky[:r1]
        glare = None
        if sun is not None and self.wet.enabled:
            seen = sun_visibility(sky_px, sun.row, sun.col)
            if seen > 0:
                glare = (sun.row, sun.col, self._sun_color[:, 0, 0] * seen)
        img = self.wet.apply(img, frame.surface, row, glare)
        if self._fog_on:
            d = np.maximum(frame.depth_m * self._ray_len - p.fog.start_m, 0.0)
            vis = np.maximum(np.exp(d * -p.fog.density_per_m), sky)  # the sky has its own colour
            img = self._fog_color + (img - self._fog_color) * vis
        if sun is not None:
            img += self._sun_color * (sun.glow * (VEILING_GLARE - VEILING_GLARE * sky))
        if self.rain.enabled:
            img = np.ascontiguousarray(img)
            self.rain.apply(img, self.frame_index)
        self.frame_index += 1
        return self.grader.apply(img)


def sun_visibility(sky: np.ndarray, row: float, col: float, radius: int = 2) -> float:
    """Share of sky pixels around the sun's pixel (1 when the sun is above the image: assumed clear)."""
    h, w = sky.shape
    r, c = int(round(row)), int(round(col))
    if r < 0:
        return 1.0 if -radius <= c < w + radius else 0.0
    if r >= h or c < -radius or c >= w + radius:
        return 0.0
    patch = sky[max(0, r - radius):r + radius + 1, max(0, c - radius):c + radius + 1]
    return float(patch.mean()) if patch.size else 0.0
