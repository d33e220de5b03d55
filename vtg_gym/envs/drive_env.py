"""``vtg_gym/Drive-v0``: goal-directed urban driving from a front camera, on PyBullet.

## Env card

**Task.** Drive a physical vehicle along a planned route from a random start to a random goal in a
town, following the high-level command (turn left, turn right, keep straight), without hitting
anything, in time.

**Observation** (``gymnasium.spaces.Dict``):

| key | space | meaning |
|---|---|---|
| ``image`` | Box(0, 255, (H, W, 3), uint8) | front camera RGB, default 88 x 200 |
| ``speed`` | Box(-20, 80, (1,), float32) | forward speed [m/s] |
| ``command`` | Discrete(3) | 0 turn left, 1 turn right, 2 keep straight |
| ``odometry`` | Box((-5000, -5000, -pi), (5000, 5000, pi), (3,), float32) | x, y [m] and yaw [rad] relative to the episode's start pose (x forward, y left at the start) |

The history of past frames and motions (12 frames for VTGNet) is the agent's business (VTGNet's
driver keeps its own rolling buffer of frame features and motions: ``agents.driving``).

With ``observation="state"`` the observation is instead a ``Box(-10, 10, (22,), float32)`` of
kinematic features for privileged RL (nothing is rendered): speed, lane offset and heading error, the
route's relative heading and lateral position 5, 10, 20 and 30 m ahead, the command one-hot, the gap
and closing speed to the nearest vehicle and pedestrian in the ego's corridor, and the gap and time to
where the first vehicle and pedestrian to cross into the corridor enter it, each divided by a
documented scale (``vtg_gym.envs.state_obs.STATE_FEATURES``; the README's table). With
``observation="camera+state"`` the camera Dict gains that vector as ``state``.

**Action**: Box([-1, 0, 0], [1, 1, 1], float32): steer (-1 full right .. +1 full left, scaled by the
vehicle's maximum steering angle), throttle and brake (CARLA's convention). A NaN, inf or wrongly
shaped action raises ValueError. An out-of-range action is clipped to the box; ``info["action_clipped"]``
says so and a warning is issued once per env.

**Reward**: dense, route-progress based (``vtg_gym.envs.reward``): metres driven along the route, minus
lane-offset, heading-error and overspeed penalties per step; -50 for a collision or leaving the route,
+50 for reaching the goal.

**Termination**: a collision of the ego vehicle with anything but the ground (``info["collision"]`` is
``static``, ``vehicle`` or ``pedestrian``); the goal reached within ``goal_tolerance_m``; more than
``off_route_m`` from the route. **Truncation**: at ``route_length / time_limit_speed_kmh +
time_limit_extra_s`` (default 15 km/h and 20 s), like CARLA's benchmarks.

**Info**: ``position`` (x, y, z world, m), ``yaw`` (rad), ``speed`` (m/s), ``route_progress_m``,
``route_completion`` (0..1), ``route_length_m``, ``distance_to_goal_m``, ``lane_offset_m`` (left
positive), ``heading_error_rad``, ``collision`` (none/static/vehicle/pedestrian), ``command`` (int) and
``command_name``, ``town``, ``vehicle``, ``weather``, ``traffic``, ``time_s``, ``time_limit_s``,
``action_applied``, ``action_clipped``, after each step ``reward_terms`` (the reward's terms by name,
``vtg_gym.envs.reward.TERMS``; they sum to the reward), and on the last step ``outcome`` (success,
collision, timeout, off_route). With ``privileged_info=True``, also ``privileged``: the expert's inputs
as plain arrays (``vtg_gym.envs.privileged_info``); with ``semantic_labels=True``, ``semantic``: the
observed image's per-pixel classes (uint8 HxW, ``vtg_gym.render.labels.SEMANTIC_CLASSES``).

**Seeding**: ``reset(seed=s)`` fixes the route, the weather (when sampled), the traffic and every random
detail; the same seed and the same actions give bit-identical observations.

**Options**: every field of ``vtg_gym.envs.config.DriveConfig`` is a keyword of ``gymnasium.make``.
``reset(options={"weather": name})`` overrides the weather of one episode (any valid name).

## Version history

- v0: the only version so far (before a release, fixes changed episodes without a new id). From here
  a change that drives any episode differently (same seed, same actions) gets a new ``-vN`` and a line
  here; additions that leave every episode as it was keep the id (stop 51: ``info["reward_terms"]``).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from vtg_gym.envs.config import DriveConfig
from vtg_gym.envs.privileged_info import PRIVILEGED_KEY
from vtg_gym.envs.privileged_info import encode as encode_privileged
from vtg_gym.envs.reward import reward_terms, total_reward
from vtg_gym.envs.state_obs import STATE_BOUND, STATE_SIZE, state_vector
from vtg_gym.geometry import to_odometry_frame, wrap_angle
from vtg_gym.render.ground import GroundCaster, ground_map
from vtg_gym.routing.command import Command
from vtg_gym.routing.planner import RoutePlanner
from vtg_gym.routing.route import Route
from vtg_gym.sensors.camera import Camera, CameraConfig, CameraPose
from vtg_gym.town import load_town
from vtg_gym.traffic.base import Obstacle
from vtg_gym.vehicles.spec import VehicleSpec, get_vehicle_spec
from vtg_gym.vehicles.vehicle import VehicleState
from vtg_gym.weather.effects import WeatherRenderer
from vtg_gym.strict import choice, config_or_options
from vtg_gym.weather.presets import WEATHERS, get_weather
from vtg_gym.collision import CollisionClass
from vtg_gym.world.world import World
from vtg_gym.outcome import Outcome

@dataclass(frozen=True)
class PrivilegedState:
    """What a privileged autopilot may know: the planned route, the ego's state and route progress,
    its vehicle spec, the other road users and the env config."""

    route: Route
    ego: VehicleState
    route_progress_m: float
    vehicle: VehicleSpec
    obstacles: list[Obstacle]
    config: DriveConfig


#: The bounds of the camera observation's ``speed`` [m/s] (a measured speed outside them is clipped).
SPEED_LOW_M_S, SPEED_HIGH_M_S = -20.0, 80.0


def camera_observation_space(height: int, width: int) -> spaces.Dict:
    """The ``observation="camera"`` space for an image of ``height`` x ``width`` pixels."""
    return spaces.Dict({
        "image": spaces.Box(0, 255, (height, width, 3), np.uint8),
        "speed": spaces.Box(SPEED_LOW_M_S, SPEED_HIGH_M_S, (1,), np.float32),
        "command": spaces.Discrete(3),
        "odometry": spaces.Box(np.array([-5000, -5000, -np.pi], np.float32),
                               np.array([5000, 5000, np.pi], np.float32), (3,), np.float32),
    })


ACTION_LOW = np.array([-1.0, 0.0, 0.0], dtype=np.float32)
ACTION_HIGH = np.array([1.0, 1.0, 1.0], dtype=np.float32)
CHASE_CAMERA = CameraConfig(height=240, width=320, fov_deg=75.0, near_m=0.2, far_m=150.0)


class DriveEnv(gym.Env):
    __doc__ = __doc__
    metadata = {"render_modes": ["rgb_array"], "render_fps": 15}

    def __init__(self, render_mode: str | None = None, config: DriveConfig | None = None, **kwargs: Any):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"unknown render_mode {render_mode!r}; valid choices are [None, 'rgb_array']")
        self.config = config_or_options(DriveConfig, config, kwargs, "DriveEnv", build=DriveConfig.from_kwargs)
        self.render_mode = render_mode
        cfg = self.config
        self.metadata = dict(self.metadata, render_fps=cfg.control_hz)
        self.town = load_town(cfg.town, cfg.scenery_seed)
        self.vehicle_spec = get_vehicle_spec(cfg.vehicle)
        self.world = World(self.town, self.vehicle_spec, cfg.camera, cfg.physics_hz, cfg.traffic, cfg.traffic_density)
        self.planner = RoutePlanner(self.town.graph, cfg.command_distance_m)
        h, w = cfg.camera.height, cfg.camera.width
        self._camera_space = camera_observation_space(h, w)
        state_space = spaces.Box(-STATE_BOUND, STATE_BOUND, (STATE_SIZE,), np.float32)
        self.observation_space = {
            "camera": self._camera_space,
            "state": state_space,
            "camera+state": spaces.Dict({**self._camera_space.spaces, "state": state_space}),
        }[cfg.observation]
        self.action_space = spaces.Box(ACTION_LOW, ACTION_HIGH, (3,), np.float32)
        self._chase: Camera | None = None
        self._warned_clip = False
        self.route: Route | None = None
        self._episodes = 0
        self._blank: np.ndarray | None = None
        self._semantic: np.ndarray | None = None  # the last observed frame's classes (semantic_labels)

    # -- episode ---------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        weather = options.pop("weather", None)
        if options:
            raise ValueError(f"unknown reset option(s) {sorted(options)}; valid options are ['weather']")
        self._require_open()
        cfg = self.config
        rng = self.np_random
        self.route = self.planner.random_route(rng, *cfg.route_length_m)
        sampled = cfg.weathers[int(rng.integers(len(cfg.weathers)))]  # drawn always: the rng stream stays the same
        self.weather_name = sampled if weather is None else choice(weather, WEATHERS, "weather")
        self.weather = WeatherRenderer(get_weather(self.weather_name), cfg.camera.height, cfg.camera.width,
                                       cfg.camera.far_m, seed=int(rng.integers(2**31)), fov_deg=cfg.camera.fov_deg)
        start_xy, start_yaw = self.route.xy[0], float(self.route.yaw[0])
        first_2s = self.route.xy[: self.route.index_at(2.0 * cfg.target_speed_m_s + 5.0) + 1]
        self.world.reset(rng, start_xy, start_yaw, first_2s)
        self._start = (start_xy.copy(), start_yaw)
        self._s = 0.0
        self._t = 0.0
        self._episodes += 1
        self.time_limit_s = cfg.time_limit_s(self.route.length)
        state = self.world.ego_state()
        proj = self.route.project(state.position[:2], state.yaw, s_hint=0.0)
        self._s = proj.s
        obs = self._observe(state, proj)
        info = self._info(state, proj, CollisionClass.NONE, np.zeros(3, np.float32), False, None)
        return obs, info

    def step(self, action):
        self._require_open()
        if self.route is None:
            raise RuntimeError("call reset() before step()")
        act, clipped = self._check_action(action)
        cfg = self.config
        contact = self.world.step(float(act[0]), float(act[1]), float(act[2]), cfg.dt)
        self._t += cfg.dt
        state = self.world.ego_state()
        proj = self.route.project(state.position[:2], state.yaw, s_hint=self._s)
        progress = proj.s - self._s
        self._s = proj.s
        to_goal = float(np.linalg.norm(state.position[:2] - self.route.goal))
        outcome = None
        if contact.kind != CollisionClass.NONE:
            outcome = Outcome.COLLISION.value
        elif to_goal <= cfg.goal_tolerance_m and proj.s >= self.route.length - 2 * cfg.goal_tolerance_m:
            outcome = Outcome.SUCCESS.value
        elif cfg.off_route_m > 0 and abs(proj.lateral) > cfg.off_route_m:
            outcome = Outcome.OFF_ROUTE.value
        terminated = outcome is not None
        truncated = not terminated and self._t >= self.time_limit_s - 1e-9
        if truncated:
            outcome = Outcome.TIMEOUT.value
        terms = reward_terms(cfg.reward, progress, proj.lateral, proj.heading_error, state.speed,
                             cfg.target_speed_m_s, outcome)
        obs = self._observe(state, proj)
        info = self._info(state, proj, contact.kind, act, clipped, outcome)
        info["reward_terms"] = terms
        return obs, total_reward(terms), terminated, truncated, info

    def _check_action(self, action) -> tuple[np.ndarray, bool]:
        try:
            a = np.asarray(action, dtype=np.float64)
        except (TypeError, ValueError) as e:
            raise ValueError(f"action must be a numeric array of shape (3,) [steer, throttle, brake], got {action!r}") from e
        if a.shape != (3,):
            raise ValueError(f"action must have shape (3,) [steer, throttle, brake], got shape {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action contains NaN or inf: {a.tolist()} [steer, throttle, brake]")
        clipped = np.clip(a, ACTION_LOW, ACTION_HIGH)
        was_clipped = bool(np.any(clipped != a))
        if was_clipped and not self._warned_clip:
            warnings.warn(f"action {a.tolist()} is outside [-1..1, 0..1, 0..1] and was clipped to {clipped.tolist()} "
                          "(reported in info['action_clipped']; warned once per env)", stacklevel=3)
            self._warned_clip = True
        return clipped.astype(np.float32), was_clipped

    # -- observation and info --------------------------------------------------------------------
    def _observe(self, state, proj) -> Any:
        kind = self.config.observation
        vector = None
        if kind != "camera":
            obstacles = self.world.traffic.obstacles()
            vector = state_vector(self.route, proj.s, proj.lateral, proj.heading_error,
                                  int(self.route.command[proj.index]), state, self.vehicle_spec, obstacles)
            if kind == "state":
                return vector
        obs = self._camera_obs(state, proj.index)
        if vector is not None:
            obs["state"] = vector
        return obs

    def _camera_obs(self, state, route_index: int) -> dict[str, Any]:
        if self.config.semantic_labels:
            image, self._semantic = self.world.render_labelled(self.weather)
        elif self.config.camera_enabled:
            image = self.world.render(self.weather)
        else:
            image = self._blank
            if image is None:
                c = self.config.camera
                image = self._blank = np.zeros((c.height, c.width, 3), np.uint8)
        start_xy, yaw0 = self._start
        forward, left = to_odometry_frame(np.asarray(state.position)[:2], start_xy, yaw0)
        odo = np.array([forward, left, wrap_angle(state.yaw - yaw0)], dtype=np.float32)
        return {
            "image": image,
            "speed": np.array([np.clip(state.speed, SPEED_LOW_M_S, SPEED_HIGH_M_S)], dtype=np.float32),
            "command": int(self.route.command[route_index]),
            "odometry": np.clip(odo, self._camera_space["odometry"].low, self._camera_space["odometry"].high),
        }

    def _info(self, state, proj, collision: CollisionClass, action: np.ndarray, clipped: bool,
              outcome: str | None) -> dict[str, Any]:
        cmd = Command(int(self.route.command[proj.index]))
        info = {
            "position": state.position.copy(),
            "yaw": state.yaw,
            "speed": state.speed,
            "route_progress_m": proj.s,
            "route_completion": proj.s / self.route.length,
            "route_length_m": self.route.length,
            "distance_to_goal_m": float(np.linalg.norm(state.position[:2] - self.route.goal)),
            "lane_offset_m": proj.lateral,
            "heading_error_rad": proj.heading_error,
            "collision": collision.label,
            "command": int(cmd),
            "command_name": cmd.name.lower(),
            "town": self.config.town,
            "vehicle": self.config.vehicle,
            "weather": self.weather_name,
            "traffic": self.config.traffic,
            "time_s": self._t,
            "time_limit_s": self.time_limit_s,
            "action_applied": action.copy(),
            "action_clipped": clipped,
        }
        if outcome is not None:
            info["outcome"] = outcome
        if self.config.privileged_info:
            info[PRIVILEGED_KEY] = encode_privileged(self.privileged(), self._episodes)
        if self.config.semantic_labels:
            info["semantic"] = self._semantic
        return info

    # -- privileged access (for the expert and for analysis; agents must not use it) -------------
    def privileged(self) -> "PrivilegedState":
        """Route, ego state, progress and the other road users, as the expert autopilot sees them."""
        if self.route is None:
            raise RuntimeError("call reset() before privileged()")
        return PrivilegedState(self.route, self.world.ego_state(), self._s, self.vehicle_spec,
                               self.world.traffic.obstacles(), self.config)

    # -- rendering -------------------------------------------------------------------------------
    def render(self):
        if self.render_mode != "rgb_array":
            return None
        if self.route is None:
            raise RuntimeError("call reset() before render()")
        if self._chase is None:
            self._chase = Camera(self.world.client, CHASE_CAMERA)
            self._chase_ground = GroundCaster(ground_map(self.town), CHASE_CAMERA.height, CHASE_CAMERA.width,
                                              CHASE_CAMERA.fov_deg, CHASE_CAMERA.far_m)
            self._chase_weather = None
        pose = self.chase_pose()
        frame = self.world.render_frame(self._chase, self._chase_ground, pose, self.weather.preset.lighting)
        if self._chase_weather is None or self._chase_weather.preset is not self.weather.preset:
            self._chase_weather = WeatherRenderer(self.weather.preset, CHASE_CAMERA.height, CHASE_CAMERA.width,
                                                  CHASE_CAMERA.far_m, seed=0, fov_deg=CHASE_CAMERA.fov_deg)
        return self._chase_weather.apply(frame, pose)

    def chase_pose(self) -> CameraPose:
        """The pose of the ``render()`` camera (``CHASE_CAMERA``): 9 m behind and 4.5 m above the ego,
        looking at a point 6 m ahead of it."""
        state = self.world.ego_state()
        fwd = np.array([np.cos(state.yaw), np.sin(state.yaw), 0.0])
        eye = state.position + np.array([0, 0, 4.5]) - fwd * 9.0
        look = state.position + fwd * 6.0 - eye
        look /= np.linalg.norm(look)
        up = np.cross(np.cross(look, [0, 0, 1.0]), look)
        return CameraPose(eye, look, up / np.linalg.norm(up))

    def close(self):
        if getattr(self, "world", None) is not None:
            self.world.close()
            self.world = None

    def _require_open(self) -> None:
        if self.world is None:
            raise RuntimeError("this env is closed; make a new one: gym.make(env.spec)")

    # -- copies ----------------------------------------------------------------------------------
    def _refuse_copy(self, *_: Any) -> None:
        raise TypeError("a vtg_gym DriveEnv cannot be copied or pickled: it owns a PyBullet world, which a copy "
                        "would share (both would drive one car). Make another env, gym.make(env.spec), and reset "
                        "it with the same seed to drive the same episode")

    __deepcopy__ = _refuse_copy
    __copy__ = _refuse_copy
    __reduce_ex__ = _refuse_copy
