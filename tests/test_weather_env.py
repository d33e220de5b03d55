"""The weathers in the env: bit-identical observations for a seed under every weather (with every kind
of traffic), the weather drawn from the episode's seed, and real frames from both towns that tell the
weathers apart (fog flattens the far field, sunsets are warmer and darker than days)."""

from __future__ import annotations

import itertools

import gymnasium as gym
import numpy as np
import pytest

import vtg_gym  # noqa: F401
from vtg_gym.weather.presets import WEATHERS
from vtg_gym.weather.stats import env_weather_stats

DAYS = ("clear_day", "foggy_day", "rainy_day")
SUNSETS = ("clear_sunset", "rainy_sunset")


def rollout(env, seed: int, actions: np.ndarray) -> np.ndarray:
    obs, _ = env.reset(seed=seed)
    frames = [obs["image"].copy()]
    for a in actions:
        obs, _, term, trunc, _ = env.step(a)
        frames.append(obs["image"].copy())
        if term or trunc:
            break
    return np.stack(frames)


@pytest.mark.parametrize("traffic", ["empty", "dynamic"])
@pytest.mark.parametrize("weather", list(WEATHERS))
def test_same_seed_same_actions_bit_identical_under_every_weather(weather, traffic):
    rng = np.random.default_rng(1)
    actions = np.stack([rng.uniform(-0.2, 0.2, 25), rng.uniform(0.3, 0.8, 25), np.zeros(25)], 1).astype(np.float32)
    envs = [gym.make("vtg_gym/Drive-v0", weather=weather, traffic=traffic) for _ in range(2)]
    try:
        f1, f2 = (rollout(e, 21, actions) for e in envs)
        assert len(f1) == len(f2) > 20
        np.testing.assert_array_equal(f1, f2)
        # Reusing an env: another episode in between does not change what the seed gives.
        rollout(envs[0], 22, actions[:5])
        np.testing.assert_array_equal(rollout(envs[0], 21, actions), f1)
        if WEATHERS[weather].rain.streaks:
            # The rain layout is the episode's: another seed places other streaks.
            a = envs[0].unwrapped.weather.rain.streak_alpha(0).copy()
            envs[0].reset(seed=23)
            assert not np.array_equal(envs[0].unwrapped.weather.rain.streak_alpha(0), a)
    finally:
        for e in envs:
            e.close()


def test_sampled_weather_comes_from_the_seed():
    env = gym.make("vtg_gym/Drive-v0", weather="all", camera=dict(height=16, width=32))
    try:
        drawn = []
        for seed in range(30):
            env.reset(seed=seed)
            drawn.append(env.unwrapped.weather_name)
        again = []
        for seed in range(30):
            _, info = env.reset(seed=seed)
            again.append(info["weather"])
        assert drawn == again
        assert set(drawn) == set(WEATHERS)
    finally:
        env.close()


def test_chase_camera_renders_under_the_episode_weather():
    env = gym.make("vtg_gym/Drive-v0", weather="rainy_sunset", render_mode="rgb_array")
    try:
        env.reset(seed=0)
        img = env.render()
        assert img.dtype == np.uint8 and img.ndim == 3 and img.shape[2] == 3
        r, g, b = img.reshape(-1, 3).mean(0)
        assert r > b + 10  # warm
    finally:
        env.close()


@pytest.fixture(scope="module")
def town_stats():
    """{town: {weather: ImageStats}} over the same viewpoints (2 seeds x 2 steps) per town."""
    return {town: {w: env_weather_stats(town, w, seeds=(0, 1), checkpoints=(8, 20)) for w in WEATHERS}
            for town in ("Town01", "Town02")}


@pytest.mark.parametrize("town", ["Town01", "Town02"])
def test_weathers_really_differ_on_real_frames(town_stats, town):
    table = town_stats[town]
    for a, b in itertools.combinations(table, 2):
        d = np.abs(np.subtract(table[a].mean_rgb, table[b].mean_rgb)).max()
        assert d > 8.0, f"{town}: {a} and {b} look alike (mean colours {table[a].mean_rgb} vs {table[b].mean_rgb})"
    fog, clear = table["foggy_day"].far_contrast, table["clear_day"].far_contrast
    assert fog < 0.5 * clear, f"{town}: foggy_day far-field contrast {fog:.3f} vs clear_day {clear:.3f}"
    for s, d in itertools.product(SUNSETS, DAYS):
        assert table[s].warmth > table[d].warmth + 10, f"{town}: {s} is not warmer than {d}"
        assert table[s].luminance < 0.85 * table[d].luminance, f"{town}: {s} is not darker than {d}"
    assert table["rainy_day"].contrast < table["clear_day"].contrast  # grey, wet, hazy


def test_a_mesh_triangle_behind_the_camera_leaves_no_nan_pixels():
    """TinyRenderer does not clip at the near plane: at this pose (a motorcycle beside a Town01 kerb, found
    in a benchmark episode) a static mesh once left 752 NaN-depth black pixels in the bottom-right corner,
    and every weather turned them into a NaN cast warning. They count as nothing drawn now: the ground
    caster fills them, and every weather renders the frame without a warning."""
    import warnings

    from vtg_gym.render.frame import OBJECT
    from vtg_gym.sensors.camera import CameraConfig, CameraPose, Lighting
    from vtg_gym.town import load_town
    from vtg_gym.vehicles.spec import get_vehicle_spec
    from vtg_gym.weather.effects import WeatherRenderer
    from vtg_gym.weather.presets import get_weather
    from vtg_gym.world.world import World

    cam = CameraConfig()
    world = World(load_town("Town01"), get_vehicle_spec("motorcycle"), cam, 240, "empty", 0.0)
    try:
        pose = CameraPose(np.array([204.44509076, 98.94178188, 1.33476885]),
                          np.array([0.98494299, 0.10655095, -0.13614038]), np.array([0.13534831, 0.01466419, 0.99068956]))
        frame = world.render_frame(world.camera, world.ground, pose, Lighting())
        corner = (slice(62, 88), slice(176, 200))  # inside the old blob
        assert np.isfinite(frame.depth_m).all()
        assert (frame.surface[corner] < OBJECT).all()  # the ground, cast where nothing was drawn
        assert frame.rgb[corner].sum(axis=-1).min() > 0  # no black blob
        for name in WEATHERS:
            with warnings.catch_warnings():
                warnings.simplefilter("error", RuntimeWarning)
                img = WeatherRenderer(get_weather(name), cam.height, cam.width, cam.fov_deg, seed=0).apply(frame, pose)
            assert img.dtype == np.uint8 and img.shape == (cam.height, cam.width, 3)
    finally:
        world.close()
