"""The expert's inputs as plain data in ``info["privileged"]`` (env option ``privileged_info=True``).

With the option on, every ``reset`` and ``step`` info carries ``info["privileged"]``: a dict of numbers,
strings and numpy arrays (picklable, so it crosses ``SubprocVecEnv`` pipes and any wrapper stack):

| key | value |
|---|---|
| ``episode`` | int: how many resets this env has had (a new value = a new episode) |
| ``town``, ``vehicle`` | str: the town and the ego vehicle's name |
| ``route_lane_path`` | int64 (L,): the road graph's lanes the route runs along |
| ``route_start_index``, ``route_goal_index`` | int: the route's first and last point on its first and last lane |
| ``route_command_distance_m`` | float: how far before a junction its command is given [m] |
| ``route_ahead_xy`` | float64 (K, 2): the route's points over the next ``AHEAD_M`` metres, world frame [m] |
| ``route_progress_m`` | float: arc length driven along the route [m] |
| ``ego_position`` | float64 (3,): vehicle origin (centre of the wheelbase, on the ground), world frame [m] |
| ``ego_rotation`` | float64 (3, 3): body-to-world rotation |
| ``ego_yaw``, ``ego_roll``, ``ego_pitch`` | float [rad] |
| ``ego_speed`` | float: forward speed [m/s] |
| ``ego_velocity`` | float64 (3,): world-frame velocity [m/s] |
| ``ego_yaw_rate`` | float [rad/s] |
| ``obstacles_kind`` | int64 (n,): ``CollisionClass`` of each other road user (2 vehicle, 3 pedestrian) |
| ``obstacles_position``, ``obstacles_velocity`` | float64 (n, 2): centre [m], velocity [m/s] |
| ``obstacles_yaw``, ``obstacles_length``, ``obstacles_width`` | float64 (n,): heading [rad], footprint [m] |
| ``obstacles_path_xy``, ``obstacles_path_start`` | float64 (m, 2), int64 (n + 1,): each one's way ahead; road user ``i``'s points are ``path_xy[path_start[i]:path_start[i + 1]]`` (none when unknown) |
| ``control_hz``, ``physics_hz``, ``target_speed_kmh`` | the env's rates [Hz] and cruise speed [km/h] |

The route itself is not repeated every step: ``route_lane_path`` and its two indices rebuild it, point for
point, from the town's road graph (:func:`route_from_info`), which any process can load by name.
:func:`state_from_info` turns the dict back into the :class:`PrivilegedState` that ``env.privileged()``
returns, so the expert computes exactly what it computes from the env itself.
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import numpy as np

from vtg_gym.envs.config import DriveConfig
from vtg_gym.traffic.base import Obstacle
from vtg_gym.vehicles.spec import get_vehicle_spec
from vtg_gym.vehicles.vehicle import VehicleState
from vtg_gym.collision import CollisionClass

#: The ``info`` key of the privileged data.
PRIVILEGED_KEY = "privileged"
#: How much of the route ahead ``route_ahead_xy`` shows [m].
AHEAD_M = 50.0


def encode(state, episode: int) -> dict[str, Any]:
    """``info["privileged"]`` of a :class:`~vtg_gym.envs.drive_env.PrivilegedState`."""
    route, ego, cfg = state.route, state.ego, state.config
    lo = route.index_at(state.route_progress_m)
    hi = route.index_at(state.route_progress_m + AHEAD_M) + 1
    obs = state.obstacles
    paths = [np.asarray(o.path, np.float64).reshape(-1, 2) for o in obs]
    starts = np.zeros(len(obs) + 1, np.int64)
    starts[1:] = np.cumsum([len(p) for p in paths])
    return {
        "episode": int(episode),
        "town": cfg.town,
        "vehicle": state.vehicle.name,
        "route_lane_path": np.asarray(route.lane_path, np.int64),
        "route_start_index": int(route.start_index),
        "route_goal_index": int(route.goal_index),
        "route_command_distance_m": float(route.command_distance_m),
        "route_ahead_xy": route.xy[lo:hi].copy(),
        "route_progress_m": float(state.route_progress_m),
        "ego_position": np.array(ego.position, np.float64),
        "ego_rotation": np.array(ego.rotation, np.float64),
        "ego_yaw": float(ego.yaw),
        "ego_speed": float(ego.speed),
        "ego_velocity": np.array(ego.velocity, np.float64),
        "ego_yaw_rate": float(ego.yaw_rate),
        "ego_roll": float(ego.roll),
        "ego_pitch": float(ego.pitch),
        "obstacles_kind": np.array([int(o.kind) for o in obs], np.int64),
        "obstacles_position": np.array([o.position for o in obs], np.float64).reshape(-1, 2),
        "obstacles_yaw": np.array([o.yaw for o in obs], np.float64),
        "obstacles_velocity": np.array([o.velocity for o in obs], np.float64).reshape(-1, 2),
        "obstacles_length": np.array([o.length for o in obs], np.float64),
        "obstacles_width": np.array([o.width for o in obs], np.float64),
        "obstacles_path_xy": np.concatenate(paths) if paths else np.zeros((0, 2)),
        "obstacles_path_start": starts,
        "control_hz": float(cfg.control_hz),
        "physics_hz": int(cfg.physics_hz),
        "target_speed_kmh": float(cfg.target_speed_kmh),
    }


def route_key(data: dict[str, Any]) -> tuple:
    """What identifies the route of ``info["privileged"]`` (equal keys: the same route)."""
    return (data["town"], tuple(int(i) for i in data["route_lane_path"]), int(data["route_start_index"]),
            int(data["route_goal_index"]), float(data["route_command_distance_m"]))


@lru_cache(maxsize=16)
def _route(key: tuple):
    from vtg_gym.routing.route import Route
    from vtg_gym.town import load_town

    town, lanes, start, goal, command_distance = key
    return Route(load_town(town).graph, list(lanes), start, goal, command_distance)


def route_from_info(data: dict[str, Any]):
    """The episode's :class:`~vtg_gym.routing.route.Route`, rebuilt from the town's road graph (cached)."""
    return _route(route_key(data))


@lru_cache(maxsize=16)
def _config(town: str, vehicle: str, control_hz: float, physics_hz: int, target_speed_kmh: float) -> DriveConfig:
    return DriveConfig(town=town, vehicle=vehicle, control_hz=control_hz, physics_hz=physics_hz,
                       target_speed_kmh=target_speed_kmh)


def state_from_info(data: dict[str, Any]):
    """The :class:`~vtg_gym.envs.drive_env.PrivilegedState` that ``info["privileged"]`` was made from.
    Its ``config`` holds the town, vehicle, rates and target speed; its other fields are the defaults."""
    from vtg_gym.envs.drive_env import PrivilegedState

    ego = VehicleState(np.asarray(data["ego_position"]), np.asarray(data["ego_rotation"]), data["ego_yaw"],
                       data["ego_speed"], np.asarray(data["ego_velocity"]), data["ego_yaw_rate"], data["ego_roll"],
                       data["ego_pitch"])
    # Plain Python lists first (one C call per array): the same float64 values, no numpy scalar per number.
    lists = {k: np.asarray(data[f"obstacles_{k}"]).tolist()
             for k in ("kind", "position", "yaw", "velocity", "length", "width", "path_xy", "path_start")}
    starts, path_xy = lists["path_start"], lists["path_xy"]
    obstacles = [
        Obstacle(CollisionClass(kind), (p[0], p[1]), yaw, (v[0], v[1]), length, width,
                 tuple(map(tuple, path_xy[starts[i]:starts[i + 1]])))
        for i, (kind, p, yaw, v, length, width) in enumerate(zip(
            lists["kind"], lists["position"], lists["yaw"], lists["velocity"], lists["length"], lists["width"]))
    ]
    config = _config(data["town"], data["vehicle"], data["control_hz"], data["physics_hz"], data["target_speed_kmh"])
    return PrivilegedState(route_from_info(data), ego, data["route_progress_m"], get_vehicle_spec(data["vehicle"]),
                           obstacles, config)
