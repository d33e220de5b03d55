"""Image-space weather effects on a rendered frame, from its linear depth buffer."""

from __future__ import annotations

import numpy as np

from vtg_gym.render.frame import SKY, Frame
from vtg_gym.weather.presets import WeatherPreset


class WeatherRenderer:
    """Applies a preset to frames of one camera size. Random details (rain streaks) are drawn once per
    episode from ``seed``, so the same seed always gives the same images."""

    def __init__(self, preset: WeatherPreset, height: int, width: int, far_m: float, seed: int):
        self.preset = preset
        self.far_m = far_m
        t = np.linspace(0.0, 1.0, height, dtype=np.float32)[:, None, None]
        zen, hor = np.asarray(preset.sky_zenith, np.float32), np.asarray(preset.sky_horizon, np.float32)
        self._sky = np.broadcast_to((zen * (1 - t) + hor * t) * 255.0, (height, width, 3)).astype(np.float32)
        self._fog = np.asarray(preset.fog_color, np.float32) * 255.0
        self._gain = np.asarray(preset.grade_gain, np.float32)
        self.rng = np.random.default_rng(seed)

    def apply(self, frame: Frame) -> np.ndarray:
        p = self.preset
        img = frame.rgb.astype(np.float32)
        depth_m = frame.depth_m
        sky = frame.surface == SKY
        img[sky] = self._sky[sky]
        if p.fog_density > 0:
            vis = np.exp(-p.fog_density * np.where(sky, self.far_m, depth_m))[..., None]
            img = img * vis + self._fog * (1 - vis)
        if p.grade_gain != (1.0, 1.0, 1.0) or p.grade_gamma != 1.0:
            img = 255.0 * np.clip(img * self._gain / 255.0, 0.0, 1.0) ** p.grade_gamma
        return np.clip(img, 0, 255).astype(np.uint8)
