"""The typed, documented configuration of ``vtg_gym/Drive-v0``. Every field has a unit; unknown keys
and unknown names are errors that list the valid choices."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from vtg_gym.sensors.camera import CameraConfig
from vtg_gym.strict import check_keys, choice, field_names, finite
from vtg_gym.town.spec import available_towns
from vtg_gym.traffic.kinds import TRAFFIC_KINDS
from vtg_gym.vehicles.spec import VEHICLES
from vtg_gym.weather.presets import WEATHERS


#: The observation types (``DriveConfig.observation``).
OBSERVATIONS = ("camera", "state", "camera+state")


@dataclass(frozen=True)
class RewardConfig:
    """Dense reward per control step (see ``vtg_gym.envs.reward``).

    progress_per_m: reward per metre driven along the route (negative when going backwards).
    lane_offset_per_m: penalty per metre of distance from the lane centre, per step.
    heading_per_rad: penalty per radian of heading error, per step.
    overspeed_per_m_s: penalty per m/s above ``DriveConfig.target_speed_kmh``, per step.
    collision: one-off penalty when the episode ends in a collision.
    off_route: one-off penalty when the episode ends off the route.
    goal: one-off bonus for reaching the goal.
    """

    progress_per_m: float = 1.0
    lane_offset_per_m: float = 0.1
    heading_per_rad: float = 0.2
    overspeed_per_m_s: float = 0.1
    collision: float = 50.0
    off_route: float = 50.0
    goal: float = 50.0


@dataclass(frozen=True)
class DriveConfig:
    """Options of the driving env.

    town: which town to drive in (``Town01`` trains, ``Town02`` is the new town).
    vehicle: ``car`` (training) or ``motorcycle`` (the new vehicle).
    traffic: ``empty`` or ``dynamic`` (other vehicles and pedestrians).
    traffic_density: dynamic traffic amount, 0..1 (1 = the busiest preset); empty traffic has none to scale.
    weather: a weather name, or a tuple of names to sample one from per episode (``"all"`` = all five).
    camera: front camera resolution, field of view and clipping.
    control_hz: agent decisions per second [Hz]; the physics runs ``physics_hz / control_hz`` substeps.
    physics_hz: physics rate [Hz].
    target_speed_kmh: the speed the reward and the expert aim for [km/h] (the paper: 40).
    route_length_m: (min, max) length of the random start-to-goal route [m].
    command_distance_m: how far before a junction the turn command is given [m].
    goal_tolerance_m: the goal is reached within this distance [m].
    time_limit_speed_kmh, time_limit_extra_s: the episode is truncated after
        route_length / time_limit_speed + time_limit_extra [km/h, s].
    off_route_m: the episode ends (``off_route``) beyond this distance from the route [m]; 0 disables.
    scenery_seed: seed of the town's buildings and props (the town stays the same across episodes).
    observation: what the agent observes: ``camera`` (the Dict of image, speed, command, odometry),
        ``state`` (a Box of kinematic features for privileged RL, ``vtg_gym.envs.state_obs``; nothing is
        rendered) or ``camera+state`` (the camera Dict plus a ``state`` key).
    camera_enabled: render the front camera. False skips rendering and the ``image`` observation is
        all zeros: only for privileged agents (the expert) that do not look at it, to save time.
    privileged_info: put the expert's inputs (route, ego state, other road users) into
        ``info["privileged"]`` as plain arrays (``vtg_gym.envs.privileged_info``), so that an expert
        outside the env's process (``SubprocVecEnv``, any wrapper stack) can act: ``ExpertAgent().act(obs, info)``.
    semantic_labels: also put the camera frame's per-pixel semantic classes into ``info["semantic"]``
        (uint8 HxW, ids of ``vtg_gym.render.labels.SEMANTIC_CLASSES``: ground kinds, objects, sky,
        vehicles, pedestrians): auxiliary training targets (``python -m vtg_gym.collect --semantic``).
        Needs the camera (``camera_enabled`` and a camera observation).
    reward: reward weights.
    """

    town: str = "Town01"
    vehicle: str = "car"
    traffic: str = "empty"
    traffic_density: float = 0.5
    weather: str | tuple[str, ...] = "clear_day"
    camera: CameraConfig = field(default_factory=CameraConfig)
    control_hz: float = 15.0
    physics_hz: int = 240
    target_speed_kmh: float = 40.0
    route_length_m: tuple[float, float] = (200.0, 500.0)
    command_distance_m: float = 20.0
    goal_tolerance_m: float = 2.0
    time_limit_speed_kmh: float = 15.0
    time_limit_extra_s: float = 20.0
    off_route_m: float = 15.0
    scenery_seed: int = 0
    observation: str = "camera"
    camera_enabled: bool = True
    privileged_info: bool = False
    semantic_labels: bool = False
    reward: RewardConfig = field(default_factory=RewardConfig)

    def __post_init__(self) -> None:
        choice(self.town, available_towns(), "town")
        choice(self.vehicle, VEHICLES, "vehicle")
        choice(self.traffic, TRAFFIC_KINDS, "traffic")
        choice(self.observation, OBSERVATIONS, "observation")
        if self.semantic_labels and (not self.camera_enabled or self.observation == "state"):
            raise ValueError("semantic_labels labels the camera frame: it needs camera_enabled=True and a camera "
                             f"observation ('camera' or 'camera+state'), got camera_enabled={self.camera_enabled}, "
                             f"observation={self.observation!r}")
        if not 0.0 <= self.traffic_density <= 1.0:
            raise ValueError(f"traffic_density must be within 0..1, got {self.traffic_density}")
        self._check_weather()
        for name, cls in (("camera", CameraConfig), ("reward", RewardConfig)):
            if not isinstance(getattr(self, name), cls):
                raise ValueError(f"{name} must be a {cls.__name__} or a dict of its fields {field_names(cls)}, "
                                 f"got {getattr(self, name)!r}")
        for f in dataclasses.fields(RewardConfig):
            finite(getattr(self.reward, f.name), f"reward.{f.name}")
        for name in ("control_hz", "physics_hz", "target_speed_kmh", "goal_tolerance_m", "time_limit_speed_kmh"):
            finite(getattr(self, name), name, above=0.0)
        for name in ("time_limit_extra_s", "command_distance_m", "off_route_m"):
            finite(getattr(self, name), name, at_least=0.0)
        ratio = self.physics_hz / self.control_hz
        if abs(ratio - round(ratio)) > 1e-9 or ratio < 1:
            raise ValueError(f"physics_hz ({self.physics_hz}) must be a positive multiple of control_hz ({self.control_hz})")
        if not (isinstance(self.route_length_m, tuple) and len(self.route_length_m) == 2):
            raise ValueError(f"route_length_m must be (min, max) [m], got {self.route_length_m!r}")
        lo, hi = (finite(v, "route_length_m") for v in self.route_length_m)
        if not self.goal_tolerance_m < lo <= hi:
            raise ValueError(f"route_length_m must satisfy goal_tolerance_m ({self.goal_tolerance_m}) < min <= max, "
                             f"got {self.route_length_m}")
        if isinstance(self.scenery_seed, bool) or not isinstance(self.scenery_seed, (int, np.integer)) \
                or self.scenery_seed < 0:
            raise ValueError(f"scenery_seed must be an integer >= 0, got {self.scenery_seed!r}")

    def _check_weather(self) -> None:
        """``weather``: one name (or ``"all"``), or a non-empty tuple of names to sample from."""
        w = self.weather
        if isinstance(w, str):
            choice(w, list(WEATHERS) + ["all"], "weather")
            return
        if not isinstance(w, tuple) or not w or not all(isinstance(x, str) for x in w):
            raise ValueError(f"weather must be a name or a non-empty tuple of names from {list(WEATHERS)} "
                             f"(or 'all'), got {w!r}")
        for x in w:
            choice(x, WEATHERS, "weather")

    @property
    def weathers(self) -> tuple[str, ...]:
        """The weathers an episode samples from."""
        w = self.weather
        if w == "all":
            return tuple(WEATHERS)
        return (w,) if isinstance(w, str) else tuple(w)

    @property
    def dt(self) -> float:
        return 1.0 / self.control_hz

    @property
    def target_speed_m_s(self) -> float:
        return self.target_speed_kmh / 3.6

    def time_limit_s(self, route_length_m: float) -> float:
        return route_length_m / (self.time_limit_speed_kmh / 3.6) + self.time_limit_extra_s

    @classmethod
    def from_kwargs(cls, **kwargs: Any) -> "DriveConfig":
        """Build from flat keyword arguments (as ``gymnasium.make`` passes them); nested sections
        (``camera``, ``reward``) may be dicts or dataclasses."""
        check_keys(cls, kwargs, "vtg_gym/Drive-v0 config")
        if isinstance(kwargs.get("camera"), dict):
            check_keys(CameraConfig, kwargs["camera"], "camera config")
            kwargs["camera"] = CameraConfig(**kwargs["camera"])
        if isinstance(kwargs.get("reward"), dict):
            check_keys(RewardConfig, kwargs["reward"], "reward config")
            kwargs["reward"] = RewardConfig(**kwargs["reward"])
        for key in ("route_length_m",):
            if key in kwargs:
                kwargs[key] = tuple(kwargs[key])
        if isinstance(kwargs.get("weather"), list):
            kwargs["weather"] = tuple(kwargs["weather"])
        return cls(**kwargs)

    def replace(self, **changes: Any) -> "DriveConfig":
        return dataclasses.replace(self, **changes)
