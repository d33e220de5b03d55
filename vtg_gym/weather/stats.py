"""Image statistics that tell weathers apart: brightness, colour temperature, contrast overall and in
the far field. Used by ``experiments/weather_stats.py`` and the weather tests.

All on uint8 RGB observations; luma is Rec. 601 (0.299 R + 0.587 G + 0.114 B), 0..255.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vtg_gym.weather.grade import LUMA

#: Pixels at least this far away [m] (the sky included) make the far field.
FAR_FIELD_M = 40.0


@dataclass(frozen=True)
class ImageStats:
    """mean_rgb: mean R, G, B (0..255).
    luminance: mean luma (0..255).
    warmth: mean R minus mean B (0..255 units): > 0 is warm (orange), < 0 cool (blue).
    contrast: RMS contrast, the standard deviation of luma / 255 over the whole image.
    far_contrast: the same over the far field only (depth >= ``FAR_FIELD_M``, sky included); fog
        drives it towards 0. NaN when the frame has no far field.
    """

    mean_rgb: tuple[float, float, float]
    luminance: float
    warmth: float
    contrast: float
    far_contrast: float


def luma(image: np.ndarray) -> np.ndarray:
    """Luma (H, W) float32 of a uint8 H x W x 3 image."""
    rgb = image.astype(np.float32)
    return rgb[..., 0] * LUMA[0] + rgb[..., 1] * LUMA[1] + rgb[..., 2] * LUMA[2]


def image_stats(image: np.ndarray, depth_m: np.ndarray, far_field_m: float = FAR_FIELD_M) -> ImageStats:
    """Statistics of one observation ``image`` (uint8 H x W x 3) with its depth buffer (H x W, m)."""
    y = luma(image)
    mean = image.reshape(-1, 3).astype(np.float64).mean(axis=0)
    far = depth_m >= far_field_m
    far_c = float(y[far].std() / 255.0) if far.sum() >= 16 else float("nan")
    return ImageStats((float(mean[0]), float(mean[1]), float(mean[2])), float(y.mean()),
                      float(mean[0] - mean[2]), float(y.std() / 255.0), far_c)


def mean_stats(stats: list[ImageStats]) -> ImageStats:
    """The average of several frames' statistics (far-field contrast over the frames that have one)."""
    if not stats:
        raise ValueError("mean_stats needs at least one ImageStats")
    rgb = np.mean([s.mean_rgb for s in stats], axis=0)
    far = [s.far_contrast for s in stats if np.isfinite(s.far_contrast)]
    return ImageStats((float(rgb[0]), float(rgb[1]), float(rgb[2])), float(np.mean([s.luminance for s in stats])),
                      float(np.mean([s.warmth for s in stats])), float(np.mean([s.contrast for s in stats])),
                      float(np.mean(far)) if far else float("nan"))


def front_camera_depth(env) -> np.ndarray:
    """The depth buffer (H x W, m) of a ``vtg_gym/Drive-v0`` env's front camera at its current pose,
    the view its last observation showed (rendered again: the observation carries no depth)."""
    from vtg_gym.sensors.camera import mount_pose

    base = env.unwrapped
    world = base.world
    state = world.ego_state()
    pose = mount_pose(state.position, state.rotation, world.ego.spec.camera)
    return world.render_frame(world.camera, world.ground, pose, base.weather.preset.lighting).depth_m


#: The action of the statistics' drives: straight ahead at half throttle (steer, throttle, brake).
STRAIGHT = (0.0, 0.5, 0.0)


def env_weather_stats(town: str, weather: str, seeds: tuple[int, ...] = (0, 1, 2),
                      checkpoints: tuple[int, ...] = (8, 20), **env_options) -> ImageStats:
    """Mean statistics of real env observations: for each seed, reset and drive straight, taking the
    observation (and the depth of its view) after each checkpoint step. The weather does not change the
    physics, so every weather sees the same viewpoints."""
    import gymnasium as gym

    import vtg_gym  # noqa: F401  (registers the envs)

    env = gym.make("vtg_gym/Drive-v0", town=town, weather=weather, **env_options)
    stats = []
    try:
        action = np.asarray(STRAIGHT, np.float32)
        for seed in seeds:
            env.reset(seed=seed)
            for k in range(1, max(checkpoints) + 1):
                obs, _, term, trunc, _ = env.step(action)
                if k in checkpoints:
                    stats.append(image_stats(obs["image"], front_camera_depth(env)))
                if term or trunc:
                    break
    finally:
        env.close()
    return mean_stats(stats)
