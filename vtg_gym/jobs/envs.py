"""Building the envs that the collector and the benchmark drive: the traffic kinds available, and a
per-worker cache that keeps one env (one PyBullet client) and rebuilds it only when the condition
(town, vehicle, traffic, weather, camera) changes."""

from __future__ import annotations

import importlib
from typing import Any

import gymnasium as gym

import vtg_gym  # noqa: F401  (registers the env ids)
from vtg_gym.traffic.base import TRAFFIC_KINDS
from vtg_gym.wrappers.add_noise import AddNoise, NoiseConfig

ENV_ID = "vtg_gym/Drive-v0"
#: Traffic kinds that register themselves when their module is imported.
TRAFFIC_MODULES = {"dynamic": "vtg_gym.traffic.dynamic"}


def available_traffic() -> list[str]:
    """The traffic kinds this install can simulate (imports the self-registering ones it finds)."""
    for name, module in TRAFFIC_MODULES.items():
        if name not in TRAFFIC_KINDS:
            try:
                importlib.import_module(module)
            except ModuleNotFoundError as e:
                if e.name != module:
                    raise
    return sorted(TRAFFIC_KINDS)


def require_traffic(kind: str) -> None:
    """Raise ValueError if traffic ``kind`` is not available, saying why and what is."""
    kinds = available_traffic()
    if kind not in kinds:
        hint = (f" ({TRAFFIC_MODULES[kind]} is not installed yet)" if kind in TRAFFIC_MODULES else "")
        raise ValueError(f"traffic {kind!r} is not available{hint}; available traffic kinds are {kinds}")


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
            if "traffic" in options:
                require_traffic(options["traffic"])
            self.env = AddNoise(gym.make(ENV_ID, disable_env_checker=True, **options), noise)
            self._key = key
            self.builds += 1
        return self.env

    def close(self) -> None:
        if self.env is not None:
            self.env.close()
            self.env = None
            self._key = None
