"""The env as gymnasium and SB3 see it: checkers, spaces, bad input, config errors."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env as gym_check_env

import vtg_gym
from vtg_gym.envs.config import DriveConfig


@pytest.mark.parametrize("env_id", sorted(vtg_gym.ENV_PRESETS))
def test_checkers_pass_for_every_registered_id(env_id):
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make(env_id)
    try:
        gym_check_env(env.unwrapped, skip_render_check=True)
        sb3_check_env(env.unwrapped, warn=False)
    finally:
        env.close()


@pytest.mark.parametrize("observation", ["state", "camera+state"])
def test_checkers_pass_for_every_observation_type(observation):
    from stable_baselines3.common.env_checker import check_env as sb3_check_env

    env = gym.make("vtg_gym/Drive-v0", observation=observation, traffic="dynamic", camera={"height": 36, "width": 48})
    try:
        gym_check_env(env.unwrapped, skip_render_check=True)
        sb3_check_env(env.unwrapped, warn=False)
    finally:
        env.close()


@pytest.fixture(scope="module")
def env():
    e = gym.make("vtg_gym/Drive-v0", render_mode="rgb_array")
    e.reset(seed=3)
    yield e
    e.close()


def test_observation_layout(env):
    obs, info = env.reset(seed=4)
    assert obs["image"].shape == (88, 200, 3) and obs["image"].dtype == np.uint8
    assert obs["command"] in (0, 1, 2)
    assert obs["speed"].shape == (1,) and obs["odometry"].shape == (3,)
    assert env.observation_space.contains(obs)
    for key in ("position", "yaw", "speed", "route_completion", "distance_to_goal_m", "lane_offset_m",
                "heading_error_rad", "collision", "command", "town", "vehicle", "weather"):
        assert key in info
    assert info["collision"] == "none" and info["town"] == "Town01" and info["vehicle"] == "car"
    frame = env.render()
    assert frame.shape == (240, 320, 3) and frame.dtype == np.uint8 and frame.std() > 10


@pytest.mark.parametrize("bad, fragment", [
    ([np.nan, 0.5, 0.0], "NaN"),
    ([0.0, np.inf, 0.0], "NaN or inf"),
    ([0.0, 0.5], "shape"),
    ([[0.0, 0.5, 0.0]], "shape"),
    ("fast", "numeric"),
])
def test_bad_actions_raise_value_error(env, bad, fragment):
    env.reset(seed=5)
    with pytest.raises(ValueError, match=fragment):
        env.step(bad)


def test_the_clipping_warning_comes_once_per_env():
    import warnings

    def clipped_warnings(e, steps):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            for _ in range(steps):
                e.step(np.array([2.0, 0.5, 0.0]))
        return [w for w in caught if "clipped" in str(w.message)]

    envs = [gym.make("vtg_gym/Drive-v0", observation="state") for _ in range(2)]
    for e in envs:
        e.reset(seed=0)
    assert len(clipped_warnings(envs[0], 3)) == 1
    envs[0].reset(seed=1)
    assert len(clipped_warnings(envs[0], 2)) == 0  # once per env, not once per episode
    assert len(clipped_warnings(envs[1], 2)) == 1  # another env warns for itself
    for e in envs:
        e.close()


def test_out_of_range_action_is_clipped_and_reported(env):
    env.reset(seed=6)
    with pytest.warns(UserWarning, match="clipped"):
        _, _, _, _, info = env.step(np.array([3.0, 2.0, -1.0]))
    assert info["action_clipped"] is True
    np.testing.assert_allclose(info["action_applied"], [1.0, 1.0, 0.0])
    _, _, _, _, info = env.step(np.array([0.2, 0.5, 0.0]))
    assert info["action_clipped"] is False


@pytest.mark.parametrize("kwargs, fragment", [
    (dict(town="Town99"), "Town01"),
    (dict(vehicle="bus"), "motorcycle"),
    (dict(weather="snowy"), "clear_day"),
    (dict(traffic="rush_hour"), "empty"),
    (dict(colour="red"), "valid keys"),
    (dict(camera=dict(height=88, widht=200)), "width"),
    (dict(route_length_m=(500, 100)), "route_length_m"),
    (dict(weather="ALL"), "'rainy_sunset', 'all'"),
    (dict(control_hz=0), "control_hz must be > 0"),
    # nonsense that once passed: an empty weather list, a non-integer image size, a negative time limit,
    # a route shorter than the goal tolerance (a success at the first step), NaN and inf
    (dict(weather=[]), "non-empty tuple of names"),
    (dict(weather=3), "non-empty tuple of names"),
    (dict(camera=(88, 200)), "camera must be a CameraConfig or a dict"),
    (dict(camera=dict(height=88.5)), "whole number of pixels"),
    (dict(time_limit_extra_s=-100), "time_limit_extra_s must be >= 0"),
    (dict(route_length_m=(1, 2)), "goal_tolerance_m"),
    (dict(route_length_m=(200, 300, 400)), "must be \\(min, max\\)"),
    (dict(route_length_m=(200, float("inf"))), "route_length_m must be a finite number"),
    (dict(goal_tolerance_m=float("nan")), "goal_tolerance_m must be a finite number"),
    (dict(control_hz=float("nan")), "control_hz must be a finite number"),
    (dict(off_route_m=-5), "off_route_m must be >= 0"),
    (dict(scenery_seed=-1), "scenery_seed must be an integer >= 0"),
    (dict(reward=dict(goal=float("nan"))), "reward.goal must be a finite number"),
])
def test_bad_config_names_valid_choices(kwargs, fragment):
    with pytest.raises(ValueError, match=fragment):
        DriveConfig.from_kwargs(**kwargs)
    with pytest.raises(ValueError, match=fragment):
        gym.make("vtg_gym/Drive-v0", **kwargs)


def test_weather_list_and_all():
    assert DriveConfig(weather="all").weathers == ("clear_day", "clear_sunset", "foggy_day", "rainy_day", "rainy_sunset")
    assert DriveConfig.from_kwargs(weather=["foggy_day", "rainy_day"]).weathers == ("foggy_day", "rainy_day")


def test_time_limit_follows_route_length(env):
    _, info = env.reset(seed=7)
    cfg = env.unwrapped.config
    assert info["time_limit_s"] == pytest.approx(info["route_length_m"] / (cfg.time_limit_speed_kmh / 3.6) + cfg.time_limit_extra_s)


def test_reset_option_sets_the_weather_of_one_episode(env):
    _, info = env.reset(seed=8, options={"weather": "foggy_day"})
    assert info["weather"] == "foggy_day"
    _, info = env.reset(seed=8)
    assert info["weather"] == "clear_day"
    with pytest.raises(ValueError, match="clear_sunset"):
        env.reset(seed=8, options={"weather": "hail"})
    with pytest.raises(ValueError, match="valid options"):
        env.reset(seed=8, options={"start": 3})


def test_goal_counts_only_at_the_end_of_the_route():
    from vtg_gym.routing.planner import RoutePlanner
    from vtg_gym.town import load_town

    planner = RoutePlanner(load_town("Town02").graph)
    rng = np.random.default_rng(0)
    for _ in range(50):
        route = planner.random_route(rng, 200, 300)
        assert np.linalg.norm(route.goal - route.xy[0]) >= 20.0


def test_standing_on_the_goal_is_no_success_before_the_route_is_driven():
    """The success rule asks for the goal *and* the route's end: a car put on the goal point at the
    start of its route (its progress still there) does not succeed; it is off its route. Only when its
    progress reaches the end does the same place count."""
    import math

    env = gym.make("vtg_gym/Drive-v0", camera_enabled=False)
    try:
        _, info = env.reset(seed=3)
        base = env.unwrapped
        goal, route = base.route.goal, base.route
        yaw_end = float(route.yaw[-1])
        base.world.ego.reset(goal, yaw_end)
        _, _, terminated, _, info = env.step(np.zeros(3, np.float32))
        assert info["distance_to_goal_m"] < base.config.goal_tolerance_m
        assert terminated and info["outcome"] == "off_route"
        # The same pose, with the route driven up to a few metres before it: the goal counts.
        _, info = env.reset(seed=3)
        back = int(np.searchsorted(route.s, route.length - 3.0))
        base.world.ego.reset(route.xy[back], float(route.yaw[back]))
        base._s = float(route.s[back])
        for _ in range(200):
            _, _, terminated, truncated, info = env.step(np.array([0.0, 0.4, 0.0], np.float32))
            if terminated or truncated:
                break
        assert info["outcome"] == "success", (info["outcome"], info["distance_to_goal_m"])
        assert math.isclose(info["route_completion"], 1.0, abs_tol=0.02)
    finally:
        env.close()


def test_config_or_options_not_both_for_the_env_the_expert_and_add_noise():
    from vtg_gym.envs.config import DriveConfig
    from vtg_gym.envs.drive_env import DriveEnv
    from vtg_gym.expert.agent import ExpertAgent
    from vtg_gym.expert.config import ExpertConfig
    from vtg_gym.wrappers.add_noise import AddNoise, NoiseConfig

    with pytest.raises(ValueError, match=r"DriveEnv: pass either config= or DriveConfig options, not both \(got \['town'\]\)"):
        DriveEnv(config=DriveConfig(), town="Town01")
    with pytest.raises(ValueError, match="ExpertAgent: pass either config= or ExpertConfig options, not both"):
        ExpertAgent(ExpertConfig(), target_speed_kmh=30.0)
    with pytest.raises(ValueError, match=r"ExpertAgent options: unknown key\(s\) \['speed'\]"):
        ExpertAgent(speed=3.0)
    env = gym.make("vtg_gym/Drive-v0", camera_enabled=False)
    with pytest.raises(ValueError, match="AddNoise: pass either config= or NoiseConfig options, not both"):
        AddNoise(env, NoiseConfig(), period_s=5.0)
    assert AddNoise(env, period_s=4.0).config.period_s == 4.0
    env.close()


def test_a_copy_is_refused_and_a_closed_env_says_so():
    """A copy or a pickle of the env would share its PyBullet world (both driving one car): refused, naming
    the way to a second env; a closed env says it is closed rather than failing on a missing world."""
    import copy
    import pickle

    env = gym.make("vtg_gym/Drive-v0", observation="state")
    env.reset(seed=0)
    for make_copy in (copy.deepcopy, pickle.dumps):
        with pytest.raises(TypeError, match=r"cannot be copied or pickled.*gym\.make\(env\.spec\)"):
            make_copy(env)
    again = gym.make(env.spec)  # the way it names: the same episode in a world of its own
    np.testing.assert_array_equal(again.reset(seed=0)[0], env.reset(seed=0)[0])
    again.close()
    env.close()
    for call in (lambda: env.reset(seed=0), lambda: env.unwrapped.step(np.zeros(3, np.float32))):
        with pytest.raises(RuntimeError, match="this env is closed"):
            call()
