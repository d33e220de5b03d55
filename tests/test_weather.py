"""The weather effects on synthetic frames whose geometry is known exactly (no PyBullet): the horizon fit,
fog from depth, the wet road's darkening and mirror, the sky, the sun, rain from the seed, the grade."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from vtg_gym.render.frame import LOT, OBJECT, ROAD, SKY, Frame
from vtg_gym.weather.effects import WeatherRenderer
from vtg_gym.weather.grade import Grader
from vtg_gym.weather.horizon import HorizonEstimator
from vtg_gym.weather.presets import (CLEAR_DAY, CLEAR_SUNSET, FOGGY_DAY, RAINY_DAY, WEATHERS, Fog, Grade, Rain,
                                     WeatherPreset, WetRoad, get_weather)
from vtg_gym.weather.rain import LensRain

H, W, FAR = 88, 200, 150.0
FX = (W / 2) / math.tan(math.radians(45.0))


@dataclasses.dataclass
class Camera:
    forward: np.ndarray
    up: np.ndarray


def camera(pitch_deg: float = -8.0, roll_deg: float = 0.0, yaw_deg: float = 0.0) -> Camera:
    p, r, y = (math.radians(a) for a in (pitch_deg, roll_deg, yaw_deg))
    f = np.array([math.cos(p), 0.0, math.sin(p)])
    up = np.array([-math.sin(p), 0.0, math.cos(p)])
    right = np.cross(f, up)
    up = math.cos(r) * up - math.sin(r) * right  # roll about the optical axis
    rz = np.array([[math.cos(y), -math.sin(y), 0], [math.sin(y), math.cos(y), 0], [0, 0, 1]])
    return Camera(rz @ f, rz @ up)


def true_horizon_row(cam: Camera, col: float) -> float:
    """Row where the ray of column ``col`` is level (as GroundCaster builds rays)."""
    right = np.cross(cam.forward, cam.up)
    u = (col + 0.5 - W / 2) / FX
    v = (cam.forward[2] + u * right[2]) / cam.up[2]
    return v * FX + H / 2 - 0.5


def synthetic_frame(cam: Camera | None = None, height_m: float = 1.4, ground_class: int = ROAD,
                    ground_rgb=(70, 70, 74), size: tuple[int, int] = (H, W)) -> Frame:
    """A flat ground of one class and colour under an empty sky, seen by ``cam`` (90 degree FOV)."""
    cam = cam or camera()
    h, w = size
    fx = (w / 2) / math.tan(math.radians(45.0))
    right = np.cross(cam.forward, cam.up)
    u = (np.arange(w) + 0.5 - w / 2) / fx
    v = (np.arange(h) + 0.5 - h / 2) / fx
    uu, vv = np.meshgrid(u, v)
    dz = cam.forward[2] + uu * right[2] - vv * cam.up[2]
    t = np.where(dz < -1e-9, -height_m / np.minimum(dz, -1e-9), np.inf)
    ground = t < FAR
    depth = np.where(ground, t, FAR).astype(np.float32)
    surface = np.where(ground, ground_class, SKY).astype(np.uint8)
    rgb = np.zeros((h, w, 3), np.uint8)
    rgb[ground] = ground_rgb
    return Frame(rgb, depth, surface)


def only(preset: WeatherPreset, **parts) -> WeatherPreset:
    """``preset`` with everything but ``parts`` neutral (no fog, wet road, rain or grade)."""
    neutral = dict(fog=Fog(), wet=WetRoad(), rain=Rain(), grade=Grade())
    neutral.update(parts)
    return dataclasses.replace(preset, name=preset.name + "_only", **neutral)


def luma(img: np.ndarray) -> np.ndarray:
    return img.astype(np.float64) @ np.array([0.299, 0.587, 0.114])


# -- presets ---------------------------------------------------------------------------------------
def test_the_five_weathers_are_named_documented_presets():
    assert list(WEATHERS) == ["clear_day", "clear_sunset", "foggy_day", "rainy_day", "rainy_sunset"]
    for name, preset in WEATHERS.items():
        assert preset.name == name and len(preset.description) > 30
        assert get_weather(name) is preset
    with pytest.raises(ValueError, match="clear_day"):
        get_weather("snowy_night")
    # What makes each one: a low sun at sunset, fog, rain and a wet road.
    for p in WEATHERS.values():
        d = np.asarray(p.lighting.direction)
        elevation = math.degrees(math.atan2(d[2], np.hypot(d[0], d[1])))
        assert (elevation < 20) == ("sunset" in p.name), (p.name, elevation)
        assert (p.rain.streaks > 0 and p.rain.droplets > 0 and p.wet.wetness > 0) == ("rainy" in p.name)
    others = max(p.fog.density_per_m for p in WEATHERS.values() if p is not FOGGY_DAY)
    assert FOGGY_DAY.fog.density_per_m > 3 * others  # visibility at least 3x shorter than any other


# -- horizon ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("pitch,roll", [(-8.0, 0.0), (-3.0, 0.0), (-14.0, 0.0), (-8.0, 2.5)])
def test_horizon_fit_recovers_pitch_and_roll_from_depth(pitch, roll):
    cam = camera(pitch, roll)
    frame = synthetic_frame(cam)
    row, slope = HorizonEstimator(H, W, fallback_row=0.0).fit(frame.depth_m, frame.surface)
    centre = (W - 1) / 2
    assert row == pytest.approx(true_horizon_row(cam, centre), abs=0.05)
    assert slope == pytest.approx(true_horizon_row(cam, centre + 1) - true_horizon_row(cam, centre), abs=1e-3)


def test_horizon_falls_back_when_no_ground_is_in_view():
    frame = synthetic_frame()
    frame.surface[:] = OBJECT
    assert HorizonEstimator(H, W, fallback_row=29.5).fit(frame.depth_m, frame.surface) == (29.5, 0.0)


# -- fog -------------------------------------------------------------------------------------------
def test_fog_from_depth_flattens_the_far_field_but_not_the_near():
    rng = np.random.default_rng(0)
    rgb = rng.integers(0, 256, (H, W, 3), dtype=np.uint8)
    depth = np.full((H, W), 8.0, np.float32)
    depth[:, W // 2:] = 90.0
    frame = Frame(rgb, depth, np.full((H, W), OBJECT, np.uint8))
    raw = luma(rgb)
    contrast = {}
    for preset in (CLEAR_DAY, FOGGY_DAY):
        out = luma(WeatherRenderer(only(preset, fog=preset.fog), H, W, FAR, seed=0).apply(frame))
        near, far = slice(0, W // 2), slice(W // 2, W)
        contrast[preset.name] = (out[:, near].std() / raw[:, near].std(), out[:, far].std() / raw[:, far].std())
    assert contrast["clear_day"][0] > 0.95 and contrast["clear_day"][1] > 0.8
    assert contrast["foggy_day"][0] > 0.6  # 8 m: still clearly visible
    assert contrast["foggy_day"][1] < 0.05  # 90 m: gone in the fog


# -- wet road --------------------------------------------------------------------------------------
def test_wet_road_is_darker_and_mirrors_what_stands_above_the_horizon():
    frame = synthetic_frame()
    row = int(true_horizon_row(camera(), (W - 1) / 2))
    # A white building front above the horizon in columns 90..110.
    frame.rgb[row - 12:row - 1, 90:110] = 240
    frame.surface[row - 12:row - 1, 90:110] = OBJECT
    frame.depth_m[row - 12:row - 1, 90:110] = 60.0
    dry = WeatherRenderer(only(RAINY_DAY), H, W, FAR, seed=0).apply(frame)
    wet = WeatherRenderer(only(RAINY_DAY, wet=RAINY_DAY.wet), H, W, FAR, seed=0).apply(frame)
    mirror = slice(row + 3, row + 12)
    lit, plain = luma(wet[mirror, 92:108]).mean(), luma(wet[mirror, 20:60]).mean()
    assert lit > plain + 30, (lit, plain)  # the building's reflection
    assert luma(wet[-10:]).mean() < 0.8 * luma(dry[-10:]).mean()  # darker asphalt near the car
    # Grass does not get wet.
    lot = synthetic_frame(ground_class=LOT)
    np.testing.assert_array_equal(WeatherRenderer(only(RAINY_DAY), H, W, FAR, seed=0).apply(lot),
                                  WeatherRenderer(only(RAINY_DAY, wet=RAINY_DAY.wet), H, W, FAR, seed=0).apply(lot))


# -- sky and sun -----------------------------------------------------------------------------------
@pytest.mark.parametrize("pitch", [-8.0, -2.0])
def test_sky_gradient_is_anchored_at_the_horizon(pitch):
    cam = camera(pitch)
    out = WeatherRenderer(only(CLEAR_DAY), H, W, FAR, seed=0).apply(synthetic_frame(cam)).astype(float)
    row = int(math.floor(true_horizon_row(cam, (W - 1) / 2)))
    hor = 255 * np.asarray(CLEAR_DAY.sky.horizon)
    np.testing.assert_allclose(out[row - 1, W // 2], hor, atol=12)
    top, near = out[0, W // 2], out[row - 1, W // 2]
    assert top[2] - top[0] > near[2] - near[0] + 20  # bluer high up


def test_sun_disc_appears_where_the_sun_is_and_only_with_a_pose():
    preset = only(CLEAR_SUNSET)
    d = np.asarray(preset.lighting.direction, float)
    yaw = math.degrees(math.atan2(d[1], d[0]))
    frame = synthetic_frame(camera(-8.0, yaw_deg=yaw))
    toward = camera(-8.0, yaw_deg=yaw)
    away = camera(-8.0, yaw_deg=yaw + 180)
    wr = WeatherRenderer(preset, H, W, FAR, seed=0)
    without = wr.apply(frame)
    with_sun = wr.apply(frame, toward)
    np.testing.assert_array_equal(wr.apply(frame, away), without)
    elev = math.atan2(d[2], np.hypot(d[0], d[1]))
    r = int(round(H / 2 - 0.5 - FX * math.tan(elev + math.radians(8.0))))  # pitch -8: the sun is this high
    assert 0 <= r < H
    assert luma(with_sun[r, W // 2 - 1:W // 2 + 2]).mean() > 235
    assert luma(with_sun[r, W // 2]) > luma(without[r, W // 2]) + 60


# -- rain ------------------------------------------------------------------------------------------
def test_rain_layout_comes_from_the_seed_and_the_streaks_fall():
    a, b, c = (LensRain(RAINY_DAY.rain, H, W, seed=s) for s in (7, 7, 8))
    for k in (0, 1, 5):
        np.testing.assert_array_equal(a.streak_alpha(k), b.streak_alpha(k))
    for x, y in zip(a._drops, b._drops):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(a.streak_alpha(0), c.streak_alpha(0))
    assert not np.array_equal(a._drops[0], c._drops[0])
    # Falling: frame k is frame 0 shifted down (and sideways along the slant) by k steps.
    dy, dx = a._step
    assert dy > 0
    np.testing.assert_array_equal(a.streak_alpha(1), np.roll(a.streak_alpha(0), (dy, dx), axis=(0, 1)))
    assert a.streak_alpha(0).max() > 0.1 and 0.01 < (a.streak_alpha(0) > 0.05).mean() < 0.4


def test_renderer_is_bit_deterministic_per_seed_and_rain_animates():
    frame = synthetic_frame()
    runs = []
    for seed in (3, 3, 4):
        wr = WeatherRenderer(RAINY_DAY, H, W, FAR, seed=seed)
        runs.append([wr.apply(frame) for _ in range(4)])
    for x, y in zip(runs[0], runs[1]):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(runs[0][0], runs[2][0])
    assert not np.array_equal(runs[0][0], runs[0][1])  # the streaks moved
    dry = WeatherRenderer(CLEAR_DAY, H, W, FAR, seed=3)
    np.testing.assert_array_equal(dry.apply(frame), dry.apply(frame))


@pytest.mark.parametrize("name", list(WEATHERS))
@pytest.mark.parametrize("size", [(8, 8), (88, 200), (240, 320)])
def test_apply_gives_uint8_images_at_any_size_and_leaves_the_frame_alone(name, size):
    d = get_weather(name).lighting.direction
    cam = camera(yaw_deg=math.degrees(math.atan2(d[1], d[0])))  # the sun in view, where there is one
    frame = synthetic_frame(cam, size=size)
    before = frame.rgb.copy(), frame.depth_m.copy(), frame.surface.copy()
    out = WeatherRenderer(get_weather(name), *size, FAR, seed=1).apply(frame, cam)
    assert out.dtype == np.uint8 and out.shape == (*size, 3) and out.flags.c_contiguous
    for x, y in zip(before, (frame.rgb, frame.depth_m, frame.surface)):
        np.testing.assert_array_equal(x, y)


# -- grade -----------------------------------------------------------------------------------------
def test_tone_curve_keeps_black_and_white_and_is_monotonic():
    ramp = np.broadcast_to(np.linspace(0, 255, 256, dtype=np.float32), (3, 1, 256)).copy()
    for tone in (-0.5, 0.0, 0.13, 0.5):
        out = Grader(Grade(tone=tone), 1, 256).apply(ramp.copy())[0, :, 0].astype(int)
        assert out[0] == 0 and out[-1] == 255 and np.all(np.diff(out) >= 0)
        if tone > 0:
            assert out[128] < 127
    with pytest.raises(ValueError):
        Grader(Grade(tone=1.5), 4, 4)


def test_a_registered_weather_is_for_envs_and_leaves_the_benchmark_tasks_alone():
    """``register_weather`` adds a preset the env accepts; the benchmark's tasks keep the paper's five
    (no side effect on Table IV's episodes), and the paper's five cannot be replaced."""
    import dataclasses

    import gymnasium as gym
    import pytest

    import vtg_gym  # noqa: F401
    from vtg_gym.benchmark.tasks import task_episodes
    from vtg_gym.weather.presets import PAPER_WEATHERS, WEATHERS, get_weather, register_weather

    before = [ep.spec for ep in task_episodes("TrainingConditions-Empty", 10, 0)]
    mine = dataclasses.replace(get_weather("foggy_day"), name="my_fog")
    register_weather(mine)
    try:
        assert [ep.spec for ep in task_episodes("TrainingConditions-Empty", 10, 0)] == before
        assert {ep.spec.weather for ep in task_episodes("TrainingConditions-Empty", 10, 0)} == set(PAPER_WEATHERS)
        env = gym.make("vtg_gym/Drive-v0", camera={"height": 16, "width": 24})
        try:
            _, info = env.reset(seed=0, options={"weather": "my_fog"})
            assert info["weather"] == "my_fog"
        finally:
            env.close()
        with pytest.raises(ValueError, match="one of the paper's weathers"):
            register_weather(dataclasses.replace(mine, name="clear_day"))
    finally:
        WEATHERS.pop("my_fog", None)
