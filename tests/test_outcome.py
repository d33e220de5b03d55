"""Episode outcomes are one str enum (vtg_gym.outcome): the env's plain strings compare equal to it,
and files and logs keep the plain strings."""

import json

import gymnasium as gym
import numpy as np

import vtg_gym  # noqa: F401
from vtg_gym.dataset import OUTCOMES
from vtg_gym.outcome import CRASHES, Outcome


def test_outcomes_are_plain_strings_at_the_boundaries():
    assert OUTCOMES == ("success", "collision", "timeout", "off_route")
    assert Outcome("timeout") is Outcome.TIMEOUT and "success" == Outcome.SUCCESS
    assert json.dumps({"outcome": Outcome.OFF_ROUTE}) == '{"outcome": "off_route"}'
    assert f"{Outcome.COLLISION}" == "collision" and str(Outcome.SUCCESS) == "success"
    assert set(CRASHES) <= set(OUTCOMES) and Outcome.TIMEOUT not in CRASHES


def test_the_env_ends_an_episode_with_a_plain_outcome_string():
    env = gym.make("vtg_gym/Drive-v0", observation="state", traffic="empty", route_length_m=(60.0, 70.0),
                   time_limit_speed_kmh=1000.0, time_limit_extra_s=1.0)  # about 1.2 s
    env.reset(seed=0)
    while True:
        _, _, terminated, truncated, info = env.step(np.float32([0.0, 0.0, 1.0]))  # stands still
        if terminated or truncated:
            break
    env.close()
    assert type(info["outcome"]) is str and info["outcome"] == Outcome.TIMEOUT
