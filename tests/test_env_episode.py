"""The env's episode rules as the README states them: the reward formula and its terminal terms, the
time limit, off-route and collision termination, the odometry frame, and the registered ids."""

import re
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import vtg_gym  # noqa: F401
from test_expert import ScriptedTraffic, straight_start  # noqa: F401  (registers scripted_test traffic)
from vtg_gym.envs.reward import TERMS
from vtg_gym.weather.presets import WEATHERS
from vtg_gym.collision import CollisionClass

WEIGHTS = dict(progress_per_m=2.0, lane_offset_per_m=0.3, heading_per_rad=0.7, overspeed_per_m_s=0.5,
               collision=11.0, off_route=13.0, goal=17.0)


def _expected(prev, info, target, terminal=0.0):
    w = WEIGHTS
    return (w["progress_per_m"] * (info["route_progress_m"] - prev["route_progress_m"])
            - w["lane_offset_per_m"] * abs(info["lane_offset_m"]) - w["heading_per_rad"] * abs(info["heading_error_rad"])
            - w["overspeed_per_m_s"] * max(0.0, info["speed"] - target) + terminal)


def test_reward_is_the_documented_formula_with_the_reward_option():
    env = gym.make("vtg_gym/Drive-v0", camera_enabled=False, reward=WEIGHTS, target_speed_kmh=18.0, off_route_m=0.0)
    _, prev = env.reset(seed=1)
    rewards = []
    for k in range(90):  # speed up past 18 km/h (overspeed) while weaving (lane offset, heading error)
        action = np.array([0.3 * np.sin(k / 6), 1.0, 0.0], np.float32)
        _, r, term, trunc, info = env.step(action)
        assert not (term or trunc)
        assert r == pytest.approx(_expected(prev, info, 5.0), abs=1e-6)
        terms = info["reward_terms"]  # each term apart, as RL users inspect them; they sum to the reward
        assert tuple(terms) == TERMS and sum(terms.values()) == pytest.approx(r, abs=1e-12)
        assert terms["progress"] == pytest.approx(2.0 * (info["route_progress_m"] - prev["route_progress_m"]))
        assert terms["lane_offset"] == pytest.approx(-0.3 * abs(info["lane_offset_m"])) and terms["terminal"] == 0.0
        rewards.append(r)
        prev = info
    assert info["speed"] > 6.0 and abs(info["lane_offset_m"]) > 0.05  # every term was exercised
    env.close()


def test_time_limit_truncates_with_timeout_and_no_terminal_reward():
    env = gym.make("vtg_gym/Drive-v0", camera_enabled=False, reward=WEIGHTS, time_limit_speed_kmh=1000.0,
                   time_limit_extra_s=2.0)
    _, prev = env.reset(seed=2)
    limit = prev["time_limit_s"]
    assert limit == pytest.approx(prev["route_length_m"] / (1000 / 3.6) + 2.0)
    steps = 0
    while True:
        _, r, term, trunc, info = env.step(np.zeros(3, np.float32))  # standing still
        steps += 1
        if term or trunc:
            break
        assert info["time_s"] < limit
        prev = info
    assert trunc and not term and info["outcome"] == "timeout"
    assert info["time_s"] == pytest.approx(np.ceil(limit * 15 - 1e-6) / 15)
    assert r == pytest.approx(_expected(prev, info, 40 / 3.6), abs=1e-6)  # no terminal term
    env.close()


def test_leaving_the_route_terminates_with_off_route_and_its_penalty():
    env = gym.make("vtg_gym/Drive-v0", camera_enabled=False, reward=WEIGHTS, off_route_m=2.0)
    _, prev = env.reset(seed=seed_with_straight_start())
    for _ in range(300):
        _, r, term, trunc, info = env.step(np.array([1.0, 0.6, 0.0], np.float32))  # full left
        if term or trunc:
            break
        assert abs(info["lane_offset_m"]) <= 2.0
        prev = info
    assert term and info["outcome"] == "off_route" and info["lane_offset_m"] > 2.0  # left of the route
    assert r == pytest.approx(_expected(prev, info, 40 / 3.6, -WEIGHTS["off_route"]), abs=1e-6)
    env.close()


def seed_with_straight_start():
    env = gym.make("vtg_gym/Drive-v0", camera_enabled=False)
    try:
        return straight_start(env.unwrapped)
    finally:
        env.close()


def test_a_collision_terminates_with_its_class_and_penalty():
    env = gym.make("vtg_gym/Drive-v0", camera_enabled=False, reward=WEIGHTS, traffic="scripted_test")
    env.reset(seed=seed_with_straight_start())
    route = env.unwrapped.route
    i = route.index_at(15.0)
    env.unwrapped.world.traffic.configure(CollisionClass.VEHICLE, (4.5, 1.8), route.xy[i], float(route.yaw[i]), (0, 0))
    prev = env.step(np.zeros(3, np.float32))[-1]
    for _ in range(200):
        _, r, term, trunc, info = env.step(np.array([0.0, 1.0, 0.0], np.float32))
        if term or trunc:
            break
        prev = info
    assert term and info["outcome"] == "collision" and info["collision"] == "vehicle"
    assert r == pytest.approx(_expected(prev, info, 40 / 3.6, -WEIGHTS["collision"]), abs=1e-6)
    assert info["reward_terms"]["terminal"] == -WEIGHTS["collision"]
    env.close()


def test_odometry_is_x_forward_y_left_of_the_start_pose():
    env = gym.make("vtg_gym/Drive-v0", camera_enabled=False)
    obs, info = env.reset(seed=seed_with_straight_start())
    np.testing.assert_allclose(obs["odometry"], 0.0, atol=0.05)
    start = info["position"][:2].copy()
    for _ in range(45):
        obs, _, _, _, info = env.step(np.array([0.0, 0.6, 0.0], np.float32))
    driven = float(np.linalg.norm(info["position"][:2] - start))
    x, y, yaw = obs["odometry"]
    assert driven > 5.0 and x == pytest.approx(driven, rel=0.02) and abs(y) < 0.1 and abs(yaw) < 0.02
    for _ in range(30):  # then turn left: y and yaw grow positive, the car is left of its lane centre
        obs, _, _, _, info = env.step(np.array([0.5, 0.4, 0.0], np.float32))
    x2, y2, yaw2 = obs["odometry"]
    assert x2 > x and y2 > 0.5 and yaw2 > 0.2 and info["lane_offset_m"] > 0.3
    env.close()


def _readme_ids():
    text = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    rows = re.findall(r"^\| `(vtg_gym/Drive[^`]*)` \| (\w+) \| (\w+) \| (\w+) \| (\w+) \|$", text, re.M)
    return {r[0]: r[1:] for r in rows}


def test_each_registered_id_is_as_the_readme_table_says():
    table = _readme_ids()
    assert set(table) == set(vtg_gym.ENV_PRESETS)
    for env_id, (town, vehicle, traffic, weather) in table.items():
        env = gym.make(env_id, camera_enabled=False)
        cfg = env.unwrapped.config
        weathers = "all" if cfg.weathers == tuple(WEATHERS) and len(cfg.weathers) > 1 else cfg.weather
        assert (cfg.town, cfg.vehicle, cfg.traffic, weathers) == (town, vehicle, traffic, weather), env_id
        _, info = env.reset(seed=0)
        assert (info["town"], info["vehicle"], info["traffic"]) == (town, vehicle, traffic)
        env.close()
