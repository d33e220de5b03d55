"""Building the envs that the collector and the benchmark drive: a per-worker cache that keeps one
env (one PyBullet client) and rebuilds it only when the condition (town, vehicle, traffic, weather,
camera) changes."""

from __future__ import annotations

from typing import Any

import gymnasium as gym

import vtg_gym  # noqa: F401  (registers the env ids)
from vtg_gym.wrappers.add_noise import AddNoise, NoiseConfig

ENV_ID = "vtg_gym/Drive-v0"


class EnvCache:
    """One AddNoise-wrapped driving env, rebuilt when its options change. ``get(**options)``."""

    def __init__(self) -> None:
        self.env: gym.Env | None = None
        self._key: tuple | None = None
        self.builds = 0

    def get(self, noise: NoiseConfig, **options: Any) -> AddNoise:
        key = (noise, repr(sorted(options.items())))
        if self.env is None or key != self._key:
            self.close()
            self.env = AddNoise(gym.make(ENV_ID, disable_env_checker=True, **options), noise)
            self._key = key
            self.builds += 1
        return self.env

    def close(self) -> None:
        if self.env is not None:
            self.env.close()
            self.env = None
            self._key = None
