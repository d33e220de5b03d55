"""Gymnasium registration of the vtg_gym env ids and their presets."""

from __future__ import annotations

from typing import Any

import gymnasium as gym

ENTRY_POINT = "vtg_gym.envs.drive_env:DriveEnv"

#: id -> default options. Users may override any option in ``gymnasium.make(id, **options)``.
ENV_PRESETS: dict[str, dict[str, Any]] = {
    "vtg_gym/Drive-v0": {},
    # The six AddNoise benchmark conditions (the noise itself is the AddNoise wrapper's job).
    "vtg_gym/Drive-TrainingConditions-Empty-v0": dict(town="Town01", vehicle="car", traffic="empty", weather="all"),
    "vtg_gym/Drive-TrainingConditions-Dynamic-v0": dict(town="Town01", vehicle="car", traffic="dynamic", weather="all"),
    "vtg_gym/Drive-NewVehicle-Empty-v0": dict(town="Town01", vehicle="motorcycle", traffic="empty", weather="all"),
    "vtg_gym/Drive-NewVehicle-Dynamic-v0": dict(town="Town01", vehicle="motorcycle", traffic="dynamic", weather="all"),
    "vtg_gym/Drive-NewVehicleTown-Empty-v0": dict(town="Town02", vehicle="motorcycle", traffic="empty", weather="all"),
    "vtg_gym/Drive-NewVehicleTown-Dynamic-v0": dict(town="Town02", vehicle="motorcycle", traffic="dynamic", weather="all"),
}


def register_envs() -> None:
    for env_id, kwargs in ENV_PRESETS.items():
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point=ENTRY_POINT, kwargs=dict(kwargs), disable_env_checker=False)
